# Velodyne HDL-64E (S2, as in KITTI): 64 lasers in two blocks — upper 32 from +2.0° to -8.33° about 1/3°
# apart, lower 32 from -8.83° to -24.8° about 1/2° apart; 0.17° azimuth steps at 10 Hz; 120 m; ±2 cm.
_target_: datamodules.scans.sensor.Sensor
name: hdl64e
elevations_deg: [2.0, 1.667, 1.334, 1.0, 0.667, 0.334, 0.001, -0.333, -0.666, -0.999, -1.332, -1.665,
  -1.999, -2.332, -2.665, -2.998, -3.332, -3.665, -3.998, -4.331, -4.665, -4.998, -5.331, -5.664, -5.997,
  -6.331, -6.664, -6.997, -7.33, -7.664, -7.997, -8.33,
  -8.83, -9.345, -9.86, -10.375, -10.891, -11.406, -11.921, -12.436, -12.951, -13.466, -13.982, -14.497,
  -15.012, -15.527, -16.042, -16.557, -17.073, -17.588, -18.103, -18.618, -19.133, -19.648, -20.164,
  -20.679, -21.194, -21.709, -22.224, -22.739, -23.255, -23.77, -24.285, -24.8]
azimuth_step_deg: 0.17
max_range: 120.0
min_range: 0.9
mount_height: 1.73
range_noise: 0.02
dropout: 0.02
dark_reflectivity: 0.08
dark_dropout: 0.6
grazing_cos: 0.15
grazing_dropout: 0.7
ambient: 0.3
attenuation: 150.0
intensity_noise: 0.03
intensity_step: 0.01
gain_spread: 0.1
