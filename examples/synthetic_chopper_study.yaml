# A study on the synthetic backend (solver/backends/synthetic.py): the reference chopper's
# factors and responses, a quadratic baseline near the study's published surfaces, and the
# device model's seven physics switches plus two existing parameters, each with a known
# effect (its signature over the coded factors A, B, C, per unit strength). The discrepancy
# workflow's tests and bench/discrepancy.py hide these effects in "measured" data.
name: synthetic-stubble-chopper
description: >
  Synthetic stand-in for the chopper model: every effect a known function of the factors,
  so the discrepancy workflow's confusion matrix can be measured over hundreds of trials.
factors:
  - {name: rotor_speed, symbol: A, low: 1800, high: 2200, unit: rpm, column: rotor_speed_rpm}
  - {name: forward_speed, symbol: B, low: 0.8, high: 1.2, unit: m/s, column: forward_speed_m_s}
  - {name: clearance, symbol: C, low: 8, high: 12, unit: cm, column: clearance_cm}
design: {type: box_behnken, center_points: 5, randomize: true, seed: 20260213}
responses:
  - {name: chopping_rate, unit: "%", column: R1_chopping_rate_pct, goal: maximize,
     lower: 84.91, upper: 98.93, importance: 5}
  - {name: throwing_cv, unit: "%", column: R2_throwing_cv_pct, goal: minimize,
     lower: 8.71, upper: 10.98, importance: 3}
simulation:
  backend: synthetic
  seed: 0
  seed_sd: {chopping_rate: 0.3, throwing_cv: 0.06}
  responses:
    chopping_rate: {Intercept: 96.6, A: 1.6, B: -1.1, C: -0.9, AB: 0.4, A^2: -2.4,
                    B^2: -1.5, C^2: -2.0}
    throwing_cv: {Intercept: 10.3, A: 0.15, B: 0.2, C: -0.35, A^2: 0.2, C^2: 0.15}
  effects:
    wet_adhesion:
      description: straw clumps that low tip speeds do not tear apart
      parameter: surface_energy_scale
      signature:
        chopping_rate: {Intercept: -1.0, A: 1.4}
        throwing_cv: {Intercept: 0.25}
    air_drag:
      description: the rotor's updraft lifts lying straw into the blades
      parameter: rotor_inflow_ratio
      high: 0.2
      trial: [0.1, 0.2]
      signature:
        chopping_rate: {Intercept: 3.0, A: 6.0, A^2: 2.0}
        throwing_cv: {C: 1.0}
    moisture_bonds:
      description: wetter straw, softer and weaker bonds
      parameter: moisture_pct_change
      high: 20
      trial: [10, 20]
      signature:
        chopping_rate: {C: -0.08, C^2: 0.06}
        throwing_cv: {C: -0.02}
    swinging_flails:
      description: flails trail back under load, most at low speed
      parameter: trailing_scale
      signature:
        chopping_rate: {A^2: -1.6}
        throwing_cv: {A: -0.3}
    straw_ground:
      description: soil friction holds straw on the field, so faster feed is cut more
      parameter: friction
      signature:
        chopping_rate: {B: 1.6, AB: 0.6}
    non_steady_feed:
      description: a fluctuating feed scatters the throw
      parameter: amplitude
      signature:
        chopping_rate: {B^2: -1.0}
        throwing_cv: {Intercept: 0.4, B: 0.3}
    blade_wear:
      description: worn tips widen the clearance
      parameter: worn_length_mm
      high: 10
      trial: [5, 10]
      exponent: 1.5
      signature:
        chopping_rate: {Intercept: -0.05, C: -0.06, BC: -0.03}
    bond_strength:
      kind: existing
      description: the bonds' strength is mis-set
      parameter: relative_change
      low: -0.5
      high: 0.5
      trial: [-0.25, 0.25]
      signature:
        chopping_rate: {Intercept: -3.0, A: -1.0}
        throwing_cv: {Intercept: 0.2}
    straw_friction:
      kind: existing
      description: the straw-straw friction is mis-set
      parameter: relative_change
      low: -0.5
      high: 0.5
      trial: [-0.25, 0.25]
      signature:
        chopping_rate: {B: -0.6}
        throwing_cv: {A: 0.6, C: -0.6}
