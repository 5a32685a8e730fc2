schema: wbv_ros.model/1
name: supine_planar_litter
family: supine_planar_litter
subject: {mass_kg: 81.0, height_m: 1.82, posture: supine}
options:
  delay_s: 0.0
  pade_order: 4
  lb1x_reading: stature
  litter_mu: table14
parameters:
  px1_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  px2_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  px3_m: {value: 0.0, unit: m, source: 'nominal: sensor at the segment centre (no lever arm)'}
  k1: {value: 55448.23, unit: N/m, source: Wang 2012 Table 13}
  k2: {value: 207185.39, unit: N/m, source: Wang 2012 Table 13}
  k3: {value: 242609.46, unit: N/m, source: Wang 2012 Table 13}
  c1: {value: 172.94467, unit: N s/m, source: Wang 2012 Table 13}
  c2: {value: 3449.5632, unit: N s/m, source: Wang 2012 Table 13}
  c3: {value: 2155.1538, unit: N s/m, source: Wang 2012 Table 13}
  kr1: {value: 3132.58, unit: N m/rad, source: Wang 2012 Table 13}
  kt1: {value: 7578.2373, unit: N/m, source: Wang 2012 Table 13}
  kr2: {value: 540962.6422, unit: N m/rad, source: Wang 2012 Table 13}
  kt2: {value: 10195.0095, unit: N/m, source: Wang 2012 Table 13}
  cr1: {value: 0.00105891, unit: N m s/rad, source: Wang 2012 Table 13}
  ct1: {value: 147.3905, unit: N s/m, source: Wang 2012 Table 13}
  cr2: {value: 48681.0665, unit: N m s/rad, source: Wang 2012 Table 13}
  ct2: {value: 183.7761, unit: N s/m, source: Wang 2012 Table 13}
  kb1: {value: 61269.92, unit: N/m, source: Wang 2012 Table 14}
  cb1: {value: 126.77, unit: N s/m, source: Wang 2012 Table 14}
  kb2: {value: 44843.74, unit: N/m, source: Wang 2012 Table 14}
  cb2: {value: 361.24, unit: N s/m, source: Wang 2012 Table 14}
  kb3: {value: 62264.61, unit: N/m, source: Wang 2012 Table 14}
  cb3: {value: 645.83, unit: N s/m, source: Wang 2012 Table 14}
provenance:
  source: Wang 2012 (doi 10.17077/etd.jlrziy6t), research/thesis_check.md
  notes:
  - rigid-support K, C assembled from joint Jacobians; lb1x_reading=stature
  - litter mu from Table 14 (k_b/(k+k_b), c_b/(c+c_b)) = Table 15 rows swapped
fit: null
