schema: wbv_ros.model/1
name: seated_headneck_1dof_passive
family: seated_headneck_1dof_passive
subject: {mass_kg: 78.075, height_m: 1.81, posture: neutral}
options:
  inertia: pivot
  gravity: true
  forcing_sign: lagrangian
  anthropometry: deleva
  delay_s: 0.0
  pade_order: 4
parameters:
  k: {value: 9.14, unit: N m/rad, source: Wang 2012 Table 4}
  c: {value: 0.36, unit: N m s/rad, source: Wang 2012 Table 4}
provenance:
  source: Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md
  notes:
  - inertia=pivot, gravity=True, forcing sign=-1 (lagrangian), k_eff = 2.272 N m/rad
fit: null
