schema: wbv_ros.model/1
name: seated_headneck_2dof_passive
family: seated_headneck_2dof_passive
subject: {mass_kg: 78.075, height_m: 1.81, posture: neutral}
options:
  i2_in_i11: false
  gravity: true
  delay_s: 0.0
  pade_order: 4
parameters:
  k1: {value: 65.81563, unit: N m/rad, source: Wang 2012 Table 7}
  c1: {value: 2.303879, unit: N m s/rad, source: Wang 2012 Table 7}
  k2: {value: 37.04744, unit: N m/rad, source: Wang 2012 Table 7}
  c2: {value: 0.0927099, unit: N m s/rad, source: Wang 2012 Table 7}
provenance:
  source: Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md
  notes:
  - absolute link angles; i2_in_i11=False; anthropometry L1/L2 assumed
fit: null
