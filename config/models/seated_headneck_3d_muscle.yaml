schema: wbv_ros.model/1
name: seated_headneck_3d_muscle
family: seated_headneck_3d_muscle
subject: {mass_kg: 75.182, height_m: 1.788, posture: neutral}
options:
  geometry: printed
  inertia_form: physical
  damping: psd_projection
  delay_s: 0.0
  pade_order: 4
parameters:
  k11: {value: 7.41, unit: N m/rad, source: Wang 2012 Table 9}
  k12: {value: 2.09, unit: N m/rad, source: Wang 2012 Table 9}
  k13: {value: 0.19, unit: N m/rad, source: Wang 2012 Table 9}
  k22: {value: 8.04, unit: N m/rad, source: Wang 2012 Table 9}
  k23: {value: 1.36, unit: N m/rad, source: Wang 2012 Table 9}
  k33: {value: 0.49, unit: N m/rad, source: Wang 2012 Table 9}
  c11: {value: 0.091, unit: N m s/rad, source: Wang 2012 Table 9}
  c12: {value: 0.304, unit: N m s/rad, source: Wang 2012 Table 9}
  c13: {value: 0.0785, unit: N m s/rad, source: Wang 2012 Table 9}
  c22: {value: 0.78, unit: N m s/rad, source: Wang 2012 Table 9}
  c23: {value: 0.272, unit: N m s/rad, source: Wang 2012 Table 9}
  c33: {value: -0.0491, unit: N m s/rad, source: Wang 2012 Table 9}
  k_a1: {value: 5.8598, unit: N m/rad, source: Wang 2012 Table 10}
  c_m1: {value: 0.0073, unit: N m s/rad, source: Wang 2012 Table 10}
  P1: {value: 0.056, unit: s^2, source: Wang 2012 Table 10}
  k_a2: {value: 2.5889, unit: N m/rad, source: Wang 2012 Table 10}
  c_m2: {value: 0.0621, unit: N m s/rad, source: Wang 2012 Table 10}
  P2: {value: 0.0058, unit: s^2, source: Wang 2012 Table 10}
  k_a3: {value: 3.1404, unit: N m/rad, source: Wang 2012 Table 10}
  c_m3: {value: 0.1067, unit: N m s/rad, source: Wang 2012 Table 10}
  P3: {value: 0.1084, unit: s^2, source: Wang 2012 Table 10}
provenance:
  source: Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md
  notes:
  - geometry=printed, inertia_form=physical; forcing -m L_c J^T derived (printed alpha of Eq. 3.15 has
    sign typos)
  - damping projected to nearest PSD (eigenvalues [-0.1315, -0.0195, 0.9729] -> [0.0, 0.0, 0.9729], Frobenius
    change 0.1329)
  - muscle law per axis (Eq. 3.18 first line, form A)
fit: null
