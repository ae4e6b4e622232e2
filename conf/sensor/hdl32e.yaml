# Velodyne HDL-32E: 32 lasers from +10.67° to -30.67°, 1.33° apart; 0.16° azimuth steps at 10 Hz;
# 80-100 m range; ±2 cm.
_target_: datamodules.scans.sensor.Sensor
name: hdl32e
elevations_deg: [10.67, 9.336, 8.003, 6.669, 5.336, 4.002, 2.669, 1.335, 0.002, -1.332, -2.665, -3.999,
  -5.333, -6.666, -8.0, -9.333, -10.667, -12.0, -13.334, -14.667, -16.001, -17.335, -18.668, -20.002,
  -21.335, -22.669, -24.002, -25.336, -26.669, -28.003, -29.336, -30.67]
azimuth_step_deg: 0.16
max_range: 100.0
min_range: 1.0
mount_height: 1.9
range_noise: 0.02
dropout: 0.02
dark_reflectivity: 0.08
dark_dropout: 0.6
grazing_cos: 0.15
grazing_dropout: 0.7
ambient: 0.3
attenuation: 120.0
intensity_noise: 0.03
intensity_step: 0.01
gain_spread: 0.15
