# 2017 Chevrolet Bolt EV. Glider and ratings from public specifications; powertrain losses
# scaled from the calibrated Leaf motor (thesis Eq. 2-12). NREL's RouteE Powertrain ships a
# trained Bolt energy model (chevrolet/bolt_bev/2017) that benchmarks/bench_energy_routee.py compares with.
description: 2017 Chevrolet Bolt EV (public glider data; Leaf-scaled powertrain losses)
glider:
  road_load: physical
  mass_kg: {value: 1752.0, unit: kg, source: "GM curb weight 1616 kg (3563 lb) + 136 kg EPA test load"}
  inertial_mass_factor: {value: 1.03, unit: "1", source: "assumed as for the Leaf"}
  wheel_radius_m: {value: 0.3234, unit: m, source: "215/50R17 tyre: (17 in × 25.4 / 2 + 0.50 × 215) mm"}
  air_density_kgpm3: {value: 1.2, unit: kg/m3, source: "standard air"}
  frontal_area_m2: {value: 2.39, unit: m2, source: "Bolt EV frontal area as commonly published (~2.39 m2); unverified here"}
  drag_coef: {value: 0.308, unit: "1", source: "GM published Cd 0.308"}
  rolling_c0: {value: 0.0085, unit: "1", source: "assumed low-rolling-resistance tyre (Michelin Energy Saver A/S, typical 0.008-0.009)"}
  rolling_c1_s_per_m: {value: 0.0, unit: s/m, source: "not published"}
final_drive:
  ratio: {value: 7.05, unit: "1", source: "GM Bolt EV final drive ratio 7.05:1"}
  loss:
    form: torque_fraction
    fraction: {value: 0.012, unit: "1", source: "the Leaf's fraction, the thesis's Eq. 2-7 value (thesis scaling rule: a fraction of peak motor torque)"}
motor:
  max_torque_nm: {value: 360.0, unit: N m, source: "GM Bolt EV motor 360 N m"}
  max_power_w: {value: 150000.0, unit: W, source: "GM Bolt EV motor 150 kW"}
  losses:
    form: scaled
    reference: leaf-2013
battery:
  form: resistance
  capacity_wh: {value: 60000.0, unit: Wh, source: "GM Bolt EV 60 kWh pack"}
  usable_capacity_wh: {value: 60000.0, unit: Wh, source: "GM 2017 Bolt EV specification, 60 kWh (independent tests report ~57-60 kWh usable when new)"}
  voltage_v: {value: 350.0, unit: V, source: "96 series cells × 3.65 V nominal (LG Chem pouch cells, 96s3p)"}
  resistance_kappa_h: {value: 0.01093, unit: h, source: "the Leaf's fitted value (docs/calibrate_leaf.txt; thesis Eq. 2-14 scaling: R = kappa V^2/E = 0.0223 Ohm for this pack)"}
  max_discharge_w: {value: 160000.0, unit: W, source: "assumed: motor rating plus margin"}
  max_charge_w: {value: 70000.0, unit: W, source: "assumed regeneration/charge limit"}
  soc_start: {value: 0.9, unit: "1", source: "convention for reports"}
charging:
  connectors: {value: [type1, type1_combo], unit: "1", source: "Chevrolet Bolt EV 2017: SAE J1772 (Type 1) AC inlet, SAE CCS Combo 1 DC inlet (option); OSM socket:* names"}
  ac:
    soc_pct: {value: [0.0, 90.0, 100.0], unit: "%", source: "flat at the on-board charger's rating, tapering in the last 10 % (approximate)"}
    power_kw: {value: [7.2, 7.2, 2.0], unit: kW, source: "GM 2017 Bolt EV 7.2 kW on-board charger (GM specification); taper end approximate"}
  dc:
    soc_pct: {value: [0.0, 5.0, 48.0, 52.0, 68.0, 72.0, 84.0, 88.0, 100.0], unit: "%", source: "points of published 2017 Bolt CCS sessions (the well-known steps at ~50 % and ~70 %; e.g. Fastned's and Bjorn Nyland's charging-curve tests), read by hand: approximate, not verifiable offline"}
    power_kw: {value: [40.0, 55.0, 55.0, 38.0, 38.0, 24.0, 24.0, 12.0, 2.0], unit: kW, source: "as soc_pct: GM 55 kW peak DC fast charge (90 miles in 30 min)"}
accessory_w: {value: 300.0, unit: W, source: "assumed as for the Leaf"}
hvac:
  # Steady cabin heat balance (app/energy/climate.py): heating below heat_below_c, cooling above
  # cool_above_c, load ua_w_per_k x the difference, over a COP, capped, plus a blower. The form is
  # the usual steady-state one for EV cabins (e.g. Kambly & Bradley 2014, "Estimating the HVAC
  # energy consumption of plug-in electric vehicles", J. Power Sources 259); the values are
  # assumptions of the order such studies report for a compact car, not measurements of this one.
  ua_w_per_k: {value: 120.0, unit: W/K, source: "assumed: cabin conductance and ventilation of a compact hatchback (order 100-150 W/K): 3.4 kW of heat at -10 degC"}
  heat_below_c: {value: 18.0, unit: degC, source: "assumed heating balance point: cabin at 21 degC with ~3 K from occupants, sun and electronics"}
  cool_above_c: {value: 24.0, unit: degC, source: "assumed cooling balance point (cabin 21-22 degC; solar gains make the compressor run above ~24 degC)"}
  heat_cop: {value: 1.0, unit: "1", source: "resistive PTC heater (2017 Bolt EV: no heat pump): COP 1"}
  cool_cop: {value: 2.5, unit: "1", source: "assumed: automotive electric A/C COP of order 2-3"}
  max_heat_w: {value: 7500.0, unit: W, source: "GM 2017 Bolt EV PTC cabin heater of order 7.5 kW (as commonly published); assumed"}
  max_cool_w: {value: 3000.0, unit: W, source: "assumed: electric A/C compressor rating of order 3 kW"}
  blower_w: {value: 150.0, unit: W, source: "assumed: cabin blower at mid speed, of order 100-200 W"}
regen:
  min_speed_mps: {value: 1.4, unit: m/s, source: "assumed as for the Leaf"}
  max_power_w: {value: 70000.0, unit: W, source: "assumed regeneration limit (GM: up to 70 kW regen)"}
predictive:
  # form: loss (the ranking energy, app/energy/predictive.py): P/eta_propel (eta_regen*P when braking, capped at
  # regen_max_power_w) + loss_const_w + loss_speed_w_s_per_m*v + loss_force_w_per_n2*F^2 while moving.
  # form: thesis selects the baseline (Moniot 2017 Eq. 2-22) from the eta_accel ... coefficients below.
  form: loss
  eta_propel: {value: 0.9926, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of propulsion"}
  eta_regen: {value: 1.0, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of regeneration"}
  loss_const_w: {value: 1357.5, unit: W, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the constant loss while moving"}
  loss_speed_w_s_per_m: {value: 82.716, unit: W s/m, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the speed-proportional loss (iron, final drive)"}
  loss_force_w_per_n2: {value: 2.2276e-4, unit: W/N2, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the force-squared loss (copper, F the wheel force)"}
  regen_max_power_w: {value: 70000.0, unit: W, source: "this file's regen.max_power_w (GM: up to 70 kW regeneration; the battery charge limit is the same)"}
  # thesis form (the baseline)
  eta_accel: {value: 0.8714, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_decel: {value: 0.8098, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_cruise_intercept: {value: 0.25751, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_cruise_slope_per_mps: {value: 0.018865, unit: s/m, source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  accel_deadband_mps2: {value: 0.05, unit: m/s2, source: "this project, see app/energy/predictive.py"}
