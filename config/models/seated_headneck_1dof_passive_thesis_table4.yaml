schema: wbv_ros.model/1
name: seated_headneck_1dof_passive_thesis_table4
family: seated_headneck_1dof_passive
subject: {mass_kg: 78.075, height_m: 1.81, posture: neutral}
options:
  inertia: centroidal
  gravity: true
  forcing_sign: lagrangian
  anthropometry: deleva
  delay_s: 0.01
  pade_order: 4
parameters:
  k: {value: 9.14, unit: N m/rad, source: Wang 2012 Table 4}
  c: {value: 0.36, unit: N m s/rad, source: Wang 2012 Table 4}
provenance:
  source: 'Wang 2012 Table 4 with the reading that reproduces it (research/thesis_check.md section 1:
    J = centroidal inertia, gravity on, T_d = 10 ms)'
  notes:
  - inertia=centroidal, gravity=True, forcing sign=-1 (lagrangian), k_eff = 2.272 N m/rad
fit: null
