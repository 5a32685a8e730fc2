schema: wbv_ros.model/1
name: supine_3d_litter
family: supine_3d_litter
subject: {mass_kg: 81.0, height_m: 1.82, posture: supine}
options:
  delay_s: 0.0
  pade_order: 4
  roll_support_nm_per_rad: 0.0
  lb1x_reading: stature
parameters:
  px1_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  px2_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  px3_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  kx1: {value: 21042.4687, unit: N/m, source: Wang 2012 Table 17}
  cx1: {value: 6.23607, unit: N s/m, source: Wang 2012 Table 17}
  ky1: {value: 24968.69, unit: N/m, source: Wang 2012 Table 17}
  cy1: {value: 1.87634, unit: N s/m, source: Wang 2012 Table 17}
  kz1: {value: 109881.9, unit: N/m, source: Wang 2012 Table 17}
  cz1: {value: 118.37436, unit: N s/m, source: Wang 2012 Table 17}
  kx2: {value: 13626.3, unit: N/m, source: Wang 2012 Table 17}
  cx2: {value: 230.75564, unit: N s/m, source: Wang 2012 Table 17}
  ky2: {value: 8756.3798, unit: N/m, source: Wang 2012 Table 17}
  cy2: {value: 425.6895, unit: N s/m, source: Wang 2012 Table 17}
  kz2: {value: 83841.2631, unit: N/m, source: Wang 2012 Table 17}
  cz2: {value: 3574.1421, unit: N s/m, source: Wang 2012 Table 17}
  kx3: {value: 9147.712, unit: N/m, source: Wang 2012 Table 17}
  cx3: {value: 487.42307, unit: N s/m, source: Wang 2012 Table 17}
  ky3: {value: 6041.9735, unit: N/m, source: Wang 2012 Table 17}
  cy3: {value: 319.281, unit: N s/m, source: Wang 2012 Table 17}
  kz3: {value: 107865.1404, unit: N/m, source: Wang 2012 Table 17}
  cz3: {value: 0.15572, unit: N s/m, source: Wang 2012 Table 17}
  krx1: {value: 50005.3407, unit: N m/rad, source: Wang 2012 Table 17}
  crx1: {value: 1.0, unit: N m s/rad, source: Wang 2012 Table 17}
  kry1: {value: 772.9926, unit: N m/rad, source: Wang 2012 Table 17}
  cry1: {value: 11.0276, unit: N m s/rad, source: Wang 2012 Table 17}
  krz1: {value: 48964.02044, unit: N m/rad, source: Wang 2012 Table 17}
  crz1: {value: 2140.48901, unit: N m s/rad, source: Wang 2012 Table 17}
  krx2: {value: 50005.6369, unit: N m/rad, source: Wang 2012 Table 17}
  crx2: {value: 1.0, unit: N m s/rad, source: Wang 2012 Table 17}
  kry2: {value: 18832.442, unit: N m/rad, source: Wang 2012 Table 17}
  cry2: {value: 278.9596, unit: N m s/rad, source: Wang 2012 Table 17}
  krz2: {value: 49596.62756, unit: N m/rad, source: Wang 2012 Table 17}
  crz2: {value: 4992.05973, unit: N m s/rad, source: Wang 2012 Table 17}
  ktx1: {value: 31967.1758, unit: N/m, source: Wang 2012 Table 17}
  ctx1: {value: 14335.4643, unit: N s/m, source: Wang 2012 Table 17}
  kty1: {value: 14553.6, unit: N/m, source: Wang 2012 Table 17}
  cty1: {value: 591.9361, unit: N s/m, source: Wang 2012 Table 17}
  ktz1: {value: 122987.7866, unit: N/m, source: Wang 2012 Table 17}
  ctz1: {value: 8.0608, unit: N s/m, source: Wang 2012 Table 17}
  ktx2: {value: 38485.4276, unit: N/m, source: Wang 2012 Table 17}
  ctx2: {value: 273.85106, unit: N s/m, source: Wang 2012 Table 17}
  kty2: {value: 22719.85, unit: N/m, source: Wang 2012 Table 17}
  cty2: {value: 66.5209, unit: N s/m, source: Wang 2012 Table 17}
  ktz2: {value: 68341.0267, unit: N/m, source: Wang 2012 Table 17}
  ctz2: {value: 46061.6181, unit: N s/m, source: Wang 2012 Table 17}
  mu_kx1: {value: 0.999999, unit: '1', source: Wang 2012 Table 18}
  mu_cx1: {value: 0.00061, unit: '1', source: Wang 2012 Table 18}
  mu_ky1: {value: 0.856369, unit: '1', source: Wang 2012 Table 18}
  mu_cy1: {value: 0.48493, unit: '1', source: Wang 2012 Table 18}
  mu_kz1: {value: 0.392676, unit: '1', source: Wang 2012 Table 18}
  mu_cz1: {value: 0.9895818, unit: '1', source: Wang 2012 Table 18}
  mu_kx2: {value: 1.0, unit: '1', source: Wang 2012 Table 18}
  mu_cx2: {value: 0.69365, unit: '1', source: Wang 2012 Table 18}
  mu_ky2: {value: 0.83798, unit: '1', source: Wang 2012 Table 18}
  mu_cy2: {value: 0.79235, unit: '1', source: Wang 2012 Table 18}
  mu_kz2: {value: 1.0e-05, unit: '1', source: Wang 2012 Table 18}
  mu_cz2: {value: 0.136749, unit: '1', source: Wang 2012 Table 18}
  mu_kx3: {value: 0.531199, unit: '1', source: Wang 2012 Table 18}
  mu_cx3: {value: 0.94016, unit: '1', source: Wang 2012 Table 18}
  mu_ky3: {value: 1.0, unit: '1', source: Wang 2012 Table 18}
  mu_cy3: {value: 0.52112, unit: '1', source: Wang 2012 Table 18}
  mu_kz3: {value: 0.61578, unit: '1', source: Wang 2012 Table 18}
  mu_cz3: {value: 0.14479, unit: '1', source: Wang 2012 Table 18}
provenance:
  source: Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md
  notes:
  - physical linearisation (no Appendix C pre-load terms); Table 18 as printed
  - unrestrained whole-body roll eliminated (mass-orthogonal complement)
fit: null
