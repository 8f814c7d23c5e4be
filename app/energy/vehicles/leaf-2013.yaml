# 2013 Nissan Leaf, the thesis's test vehicle (Moniot 2017, §2.4, Appendix AA).
# The thesis's parameter table lost its digits in the PDF extraction; numbers marked
# "calibrated" are fitted by docs/calibrate_leaf.py (output docs/calibrate_leaf.txt) to the
# thesis's own results, the others come from public specifications as cited.
description: 2013 Nissan Leaf (thesis vehicle; glider and powertrain calibrated to the thesis)
glider:
  road_load: physical
  mass_kg: {value: 1588.0, unit: kg, source: "EPA equivalent test weight class 3500 lb (curb 1493 kg + 136 kg test load rounds to it); thesis Appendix AA value lost"}
  inertial_mass_factor: {value: 1.03, unit: "1", source: "assumed: rotating parts ~3 % of mass (typical for a single-speed BEV); does not affect net energy of stop-to-stop modes"}
  wheel_radius_m: {value: 0.3159, unit: m, source: "205/55R16 tyre: (16 in × 25.4 / 2 + 0.55 × 205) mm"}
  air_density_kgpm3: {value: 1.2, unit: kg/m3, source: "standard air, 20 °C sea level (FASTSim default 1.2)"}
  frontal_area_m2: {value: 2.29, unit: m2, source: "2013 Leaf frontal area as commonly published (e.g. ANL/ORNL studies); unverified here"}
  drag_coef: {value: 0.3503, unit: "1", source: "calibrated: effective Cd so that the constrained 1.5/3.5 m/s² modes give 110.4 / 93.4 kJ net wheel energy (thesis §1.7); Nissan's published Cd is 0.28-0.29, the rest is speed-squared tyre/driveline drag"}
  rolling_c0: {value: 0.009138, unit: "1", source: "calibrated with drag_coef from the 110.4/93.4 kJ pair (equivalent A = 142.3 N; EPA target A for the 2013 Leaf is ~134 N)"}
  rolling_c1_s_per_m: {value: 4.553e-5, unit: s/m, source: "EPA target coefficient B ≈ 0.0713 lbf/mph = 0.709 N·s/m divided by m·g (2013 Leaf test car list, as recalled; not verifiable offline)"}
final_drive:
  ratio: {value: 7.9377, unit: "1", source: "Nissan 2013 Leaf specification, reduction gear ratio 7.9377"}
  loss:
    form: torque_fraction
    fraction: {value: 0.012, unit: "1", source: "thesis Eq. 2-7 reads '.12' (0.012, its zero lost in the extraction); held fixed by docs/calibrate_leaf.py: its loss f·T_max·ω is proportional to speed like ki·ω, so the two cannot be fitted separately"}
motor:
  max_torque_nm: {value: 280.0, unit: N m, source: "Nissan EM57 motor, 2013 Leaf specification"}
  max_power_w: {value: 80000.0, unit: W, source: "Nissan EM57 motor, 2013 Leaf specification"}
  losses:
    form: coefficients
    kc: {value: 0.098229, unit: W/(N m)2, source: "fitted by docs/calibrate_leaf.py to the thesis's six efficiency numbers on the internal-battery basis (app/energy/analysis.py THESIS_BASIS) (copper loss, thesis Eq. 2-11); plausible range 0.02-0.3 (1.6-24 kW at 280 N m)"}
    ki: {value: 0.05, unit: W s, source: "fitted by docs/calibrate_leaf.py (hysteresis/iron loss, thesis Eq. 2-11); plausible range 0.05-5 (0.05-5 kW at 10 000 rpm); at its lower bound: with the fixed final-drive fraction 0.012 the speed-proportional loss is 0.05 + 3.36 W s, and the fit wants no more"}
    kw: {value: 2.2213e-14, unit: W s3, source: "fitted by docs/calibrate_leaf.py (windage loss, thesis Eq. 2-11); plausible range 0-1e-6 (0-1.1 kW at 10 000 rpm); at its lower bound (zero): the 120 km/h cruise wants no cubic loss"}
    const: {value: 653.9, unit: W, source: "fitted by docs/calibrate_leaf.py (constant inverter/motor loss, thesis Eq. 2-11), set by the 31.3 % cruise at 10 km/h; plausible range 100-1500 W. Degenerate with the accessory: if the thesis counted its accessory in the battery energy (Eq. 2-13), its own C would be this minus the accessory (~354 W)"}
battery:
  form: resistance
  capacity_wh: {value: 24000.0, unit: Wh, source: "Nissan 2013 Leaf specification, 24 kWh pack"}
  usable_capacity_wh: {value: 24000.0, unit: Wh, source: "Nissan 2013 Leaf specification, 24 kWh lithium-ion pack (the figure Nissan publishes; it does not publish the dash window, and independent tests report ~21-22 kWh usable when new)"}
  voltage_v: {value: 364.8, unit: V, source: "96 series cells × 3.8 V nominal (Nissan: 192 cells, 96s2p)"}
  resistance_kappa_h: {value: 0.01093, unit: h, source: "fitted by docs/calibrate_leaf.py with the motor constants (thesis Eq. 2-14, R = kappa V^2/E), bounded to R = 0.03-0.3 Ohm; gives R = 0.0606 Ohm (published 2013 Leaf pack DC resistance is of order 0.05-0.1 Ohm). Identifiable only on the internal basis, where the I2R loss is part of the efficiency (docs/calibrate_leaf.txt section 3a)"}
  max_discharge_w: {value: 90000.0, unit: W, source: "Leaf pack peak discharge ~90 kW (public data)"}
  max_charge_w: {value: 80000.0, unit: W, source: "assumed: set to the motor's 80 kW so that the fitted regen.max_power_w binds first (the thesis limits regeneration by the motor's torque, power and a minimum speed, §2.4; no battery charge limit is given); a 50 kW limit made the 3.5 m/s² high-speed modes recover 64 %, below the thesis's 71.4 % minimum"}
  soc_start: {value: 0.9, unit: "1", source: "convention for reports"}
charging:
  connectors: {value: [type1, chademo], unit: "1", source: "Nissan 2013 Leaf: SAE J1772 (Type 1) inlet for AC, CHAdeMO inlet for DC quick charge (SV/SL, optional on S); OSM socket:* names"}
  ac:
    soc_pct: {value: [0.0, 90.0, 100.0], unit: "%", source: "flat at the on-board charger's rating, tapering in the last 10 % (usual constant-current/constant-voltage end; approximate)"}
    power_kw: {value: [6.6, 6.6, 1.5], unit: kW, source: "Nissan 2013 Leaf SV/SL 6.6 kW on-board charger (S: 3.3 kW); taper end approximate"}
  dc:
    soc_pct: {value: [0.0, 5.0, 10.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0], unit: "%", source: "points of published 24 kWh Leaf CHAdeMO sessions on 50 kW chargers (e.g. Fastned's and Bjorn Nyland's charging-curve tests), read by hand: approximate, not verifiable offline"}
    power_kw: {value: [30.0, 40.0, 45.0, 44.0, 38.0, 30.0, 20.0, 10.0, 2.0], unit: kW, source: "as soc_pct: ~45 kW peak (Nissan: 50 kW CHAdeMO, 80 % in ~30 min), tapering from ~55 %"}
accessory_w: {value: 300.0, unit: W, source: "assumed constant accessory load (lights, electronics, no HVAC), order of ANL D3 2013 Leaf auxiliary power"}
hvac:
  # Steady cabin heat balance (app/energy/climate.py): heating below heat_below_c, cooling above
  # cool_above_c, load ua_w_per_k x the difference, over a COP, capped, plus a blower. The form is
  # the usual steady-state one for EV cabins (e.g. Kambly & Bradley 2014, "Estimating the HVAC
  # energy consumption of plug-in electric vehicles", J. Power Sources 259); the values are
  # assumptions of the order such studies report for a compact car, not measurements of this one.
  ua_w_per_k: {value: 120.0, unit: W/K, source: "assumed: cabin conductance and ventilation of a compact hatchback (order 100-150 W/K): 3.4 kW of heat at -10 degC"}
  heat_below_c: {value: 18.0, unit: degC, source: "assumed heating balance point: cabin at 21 degC with ~3 K from occupants, sun and electronics"}
  cool_above_c: {value: 24.0, unit: degC, source: "assumed cooling balance point (cabin 21-22 degC; solar gains make the compressor run above ~24 degC)"}
  heat_cop: {value: 1.8, unit: "1", source: "heat pump (Nissan 2013 Leaf SV/SL: heat pump, the S a PTC heater); seasonal COP of order 1.5-2.5 reported for EV heat pumps near 0 degC; assumed 1.8"}
  cool_cop: {value: 2.5, unit: "1", source: "assumed: automotive electric A/C COP of order 2-3"}
  max_heat_w: {value: 5000.0, unit: W, source: "Nissan 2013 Leaf cabin heater of order 5 kW (PTC, as commonly published); assumed"}
  max_cool_w: {value: 3000.0, unit: W, source: "assumed: electric A/C compressor rating of order 3 kW"}
  blower_w: {value: 150.0, unit: W, source: "assumed: cabin blower at mid speed, of order 100-200 W"}
regen:
  min_speed_mps: {value: 1.017, unit: m/s, source: "fitted by docs/calibrate_leaf.py (3.7 km/h; friction brakes below it); plausible range 0.5-4.5 m/s (2-16 km/h). Weakly identified: the 71.4 % deceleration minimum is the 3.5 m/s2 110 km/h mode (regeneration cap), and any value from 0.5 to ~2.4 m/s keeps all six within 0.5 point (docs/calibrate_leaf.txt section 3h)"}
  max_power_w: {value: 63510.0, unit: W, source: "fitted by docs/calibrate_leaf.py (mechanical regeneration cap); plausible range 20-80 kW (at most the motor's 80 kW). It sets the deceleration efficiency of the 2.5/3.5 m/s² high-speed modes (3.5 m/s2 from 110 km/h: the 71.4 % minimum)"}
  fraction: {value: 0.9557, unit: "1", source: "fitted by docs/calibrate_leaf.py: the motor's share of the braking above the minimum speed, the friction brakes take the rest (4.4 %; physically, blended braking on a front-driven car leaves part of the braking to the rear friction brakes; not a published Leaf figure). Not among the thesis's stated limits (torque, power, minimum speed, §2.4, which defers the regeneration logic to its ref. 2.19); without it the fit leaves the deceleration maximum +2.0 points high (docs/calibrate_leaf.txt section 3f). Plausible range 0.85-1"}
predictive:
  # form: loss (the ranking energy, app/energy/predictive.py): P/eta_propel (eta_regen*P when braking, capped at
  # regen_max_power_w) + loss_const_w + loss_speed_w_s_per_m*v + loss_force_w_per_n2*F^2 while moving.
  # form: thesis selects the baseline (Moniot 2017 Eq. 2-22) from the eta_accel ... coefficients below.
  form: loss
  eta_propel: {value: 1.0, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of propulsion"}
  eta_regen: {value: 0.98491, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of regeneration"}
  loss_const_w: {value: 795.58, unit: W, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the constant loss while moving"}
  loss_speed_w_s_per_m: {value: 84.247, unit: W s/m, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the speed-proportional loss (iron, final drive)"}
  loss_force_w_per_n2: {value: 1.5528e-4, unit: W/N2, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the force-squared loss (copper, F the wheel force)"}
  regen_max_power_w: {value: 63510.0, unit: W, source: "this file's regen.max_power_w (the lower of it and battery.max_charge_w)"}
  # thesis form (the baseline)
  eta_accel: {value: 0.86, unit: "1", source: "thesis §2.7: acceleration efficiency"}
  eta_decel: {value: 0.74, unit: "1", source: "thesis §2.7: deceleration (regeneration) efficiency"}
  eta_cruise_intercept: {value: 0.37903, unit: "1", source: "least-squares line to this file's full-model cruise efficiency on the internal basis, 10-120 km/h (docs/calibrate_leaf.txt section 4); the thesis's endpoint line would be 0.26355"}
  eta_cruise_slope_per_mps: {value: 0.016245, unit: s/m, source: "as eta_cruise_intercept (0.004513 per km/h); the thesis's endpoint line 31.3 % at 10 km/h to 85.7 % at 120 km/h has 0.017804 s/m"}
  accel_deadband_mps2: {value: 0.05, unit: m/s2, source: "this project: dead band for the cruise state, see app/energy/predictive.py"}
