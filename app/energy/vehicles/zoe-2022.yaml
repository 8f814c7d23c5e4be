# 2022 Renault Zoe ZE50 R135, copied from FASTSim 3.1's bundled vehicle
# fastsim.Vehicle.from_resource("2022_Renault_Zoe_ZE50_R135.yaml") ("FASTSim" below).
description: 2022 Renault Zoe ZE50 R135 (parameters as shipped with FASTSim 3.1)
glider:
  road_load: physical
  mass_kg: {value: 1600.0, unit: kg, source: "FASTSim mass_kilograms"}
  inertial_mass_kg: {value: 1633.82, unit: kg, source: "FASTSim: mass + num_wheels 4 × wheel_inertia 0.815 kg m2 / wheel_radius² (0.31045 m)"}
  wheel_radius_m: {value: 0.31045, unit: m, source: "FASTSim chassis.wheel_radius_meters"}
  air_density_kgpm3: {value: 1.2, unit: kg/m3, source: "FASTSim air density at the cycle's elevation (history value 1.2)"}
  frontal_area_m2: {value: 2.5121646, unit: m2, source: "FASTSim chassis.frontal_area_square_meters"}
  drag_coef: {value: 0.33, unit: "1", source: "FASTSim chassis.drag_coef"}
  rolling_c0: {value: 0.009, unit: "1", source: "FASTSim chassis.wheel_rr_coef"}
  rolling_c1_s_per_m: {value: 0.0, unit: s/m, source: "FASTSim has no speed-dependent rolling term"}
final_drive:
  ratio: {value: 9.32, unit: "1", source: "Renault Zoe R135 reduction ratio 9.32:1 (manufacturer data; FASTSim does not need it)"}
  loss:
    form: efficiency
    efficiency: {value: 0.92, unit: "1", source: "FASTSim transmission.eff_interp 0.92"}
motor:
  max_torque_nm: {value: 245.0, unit: N m, source: "Renault R135 motor peak torque 245 N m (manufacturer data; FASTSim limits power only)"}
  max_power_w: {value: 100000.0, unit: W, source: "FASTSim em.pwr_out_max_watts"}
  losses:
    form: efficiency_table
    output_power_frac: {value: [0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0], unit: "1", source: "FASTSim em.eff_interp_achieved grid (fraction of pwr_out_max)"}
    efficiency: {value: [0.84, 0.86, 0.88, 0.9, 0.91, 0.92, 0.94, 0.95, 0.95, 0.94, 0.93], unit: "1", source: "FASTSim em.eff_interp_achieved values"}
battery:
  form: efficiency
  capacity_wh: {value: 54660.0, unit: Wh, source: "FASTSim res.energy_capacity_joules 196776000 J"}
  usable_capacity_wh: {value: 51984.0, unit: Wh, source: "FASTSim res window (max_soc 0.98 - min_soc 0.029) x 54.66 kWh = 51.98 kWh; Renault publishes 52 kWh usable for the ZE50 battery"}
  efficiency: {value: 0.9848857801796105, unit: "1", source: "FASTSim res.eff_interp Constant"}
  max_discharge_w: {value: 1000000.0, unit: W, source: "FASTSim res.pwr_out_max_watts"}
  max_charge_w: {value: 1000000.0, unit: W, source: "FASTSim res.pwr_out_max_watts (FASTSim applies the same limit to charging)"}
  soc_start: {value: 0.9, unit: "1", source: "convention for reports"}
charging:
  connectors: {value: [type2, type2_combo], unit: "1", source: "Renault Zoe ZE50: Type 2 AC inlet (Chameleon charger), CCS Combo 2 DC inlet (50 kW option); OSM socket:* names"}
  ac:
    soc_pct: {value: [0.0, 85.0, 100.0], unit: "%", source: "flat at the Chameleon charger's rating, tapering above ~85 % (approximate)"}
    power_kw: {value: [22.0, 22.0, 5.0], unit: kW, source: "Renault Zoe ZE50 22 kW three-phase AC charging (Renault specification); taper end approximate"}
  dc:
    soc_pct: {value: [0.0, 10.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0], unit: "%", source: "points of published Zoe ZE50 CCS sessions on 50 kW chargers (e.g. Fastned's charging-curve page, Bjorn Nyland's tests), read by hand: approximate, not verifiable offline"}
    power_kw: {value: [40.0, 46.0, 46.0, 44.0, 40.0, 33.0, 24.0, 14.0, 4.0], unit: kW, source: "as soc_pct: Renault 50 kW DC option, ~46 kW measured peak, tapering from ~45 %"}
accessory_w: {value: 250.0, unit: W, source: "FASTSim pwr_aux_base_watts"}
hvac:
  # Steady cabin heat balance (app/energy/climate.py): heating below heat_below_c, cooling above
  # cool_above_c, load ua_w_per_k x the difference, over a COP, capped, plus a blower. The form is
  # the usual steady-state one for EV cabins (e.g. Kambly & Bradley 2014, "Estimating the HVAC
  # energy consumption of plug-in electric vehicles", J. Power Sources 259); the values are
  # assumptions of the order such studies report for a compact car, not measurements of this one.
  ua_w_per_k: {value: 120.0, unit: W/K, source: "assumed: cabin conductance and ventilation of a compact hatchback (order 100-150 W/K): 3.4 kW of heat at -10 degC"}
  heat_below_c: {value: 18.0, unit: degC, source: "assumed heating balance point: cabin at 21 degC with ~3 K from occupants, sun and electronics"}
  cool_above_c: {value: 24.0, unit: degC, source: "assumed cooling balance point (cabin 21-22 degC; solar gains make the compressor run above ~24 degC)"}
  heat_cop: {value: 2.0, unit: "1", source: "heat pump (Renault Zoe ZE50: heat pump); seasonal COP of order 1.5-2.5 reported for EV heat pumps near 0 degC; assumed 2.0"}
  cool_cop: {value: 2.5, unit: "1", source: "assumed: automotive electric A/C COP of order 2-3"}
  max_heat_w: {value: 5000.0, unit: W, source: "assumed: of the order of compact EV heaters (5 kW)"}
  max_cool_w: {value: 3000.0, unit: W, source: "assumed: electric A/C compressor rating of order 3 kW"}
  blower_w: {value: 150.0, unit: W, source: "assumed: cabin blower at mid speed, of order 100-200 W"}
regen:
  min_speed_mps: {value: 0.0, unit: m/s, source: "FASTSim BEV regenerates down to standstill (no speed threshold)"}
  max_power_w: {value: 100000.0, unit: W, source: "FASTSim em.pwr_out_max_watts"}
predictive:
  # form: loss (the ranking energy, app/energy/predictive.py): P/eta_propel (eta_regen*P when braking, capped at
  # regen_max_power_w) + loss_const_w + loss_speed_w_s_per_m*v + loss_force_w_per_n2*F^2 while moving.
  # form: thesis selects the baseline (Moniot 2017 Eq. 2-22) from the eta_accel ... coefficients below.
  form: loss
  eta_propel: {value: 0.87328, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of propulsion"}
  eta_regen: {value: 0.87881, unit: "1", source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the marginal efficiency of regeneration"}
  loss_const_w: {value: 231.38, unit: W, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the constant loss while moving"}
  loss_speed_w_s_per_m: {value: 0.61262, unit: W s/m, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the speed-proportional loss (iron, final drive)"}
  loss_force_w_per_n2: {value: 2.8013e-6, unit: W/N2, source: "fitted by docs/fit_predictive.py to this file's full model (fit_predictive.txt section 1); the force-squared loss (copper, F the wheel force)"}
  regen_max_power_w: {value: 100000.0, unit: W, source: "this file's regen.max_power_w (FASTSim em.pwr_out_max_watts; the battery limit is higher)"}
  # thesis form (the baseline)
  eta_accel: {value: 0.8682, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_decel: {value: 0.8636, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_cruise_intercept: {value: 0.76276, unit: "1", source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  eta_cruise_slope_per_mps: {value: 0.003368, unit: s/m, source: "fitted to this file's full model by docs/fit_predictive.py (output docs/fit_predictive.txt)"}
  accel_deadband_mps2: {value: 0.05, unit: m/s2, source: "this project, see app/energy/predictive.py"}
