name: scene
summary: 'DenseNet (its stem at stride 2, half the FLOPs) + metric head over a 1.6
  m and a 4 m cube in the scene frame (one direction per scan: its dominant wall direction),
  trained on wide baselines with near misses: for registering scans metres apart,
  at any heading'
command: python -m zoo.train experiment=wide data.patch.frame=scene backbone.stem_stride=2
commit: be7fa2049de726808f094d1f0809af23903365cb
data: data=synthetic (sensor hdl64e), 7 training and validation sequences
licence: simulated by this project (MIT)
trained:
  seconds: 619.753390788
  machine: AMD EPYC, 2 threads
  date: '2026-12-22T16:17:46+00:00'
fpr95:
  simulated_test: 0.0171
  real_hdl64e_drive: 0.0143
  real_hdl32e_pair: 0.003
  simulated_wide_near_miss: 0.1981
  real_hdl64e_drive_wide_near_miss: 0.2491
storage: float16
model:
  backbone:
    name: densenet
    stem_channels: 16
    growth_rate: 4
    block_layers: 2
    bottleneck_channels: 4
    dropout: 0.2
    stem_stride: 2
  head:
    name: metric
    hidden:
    - 1024
    - 512
    - 512
    - 256
  in_channels: 4
  channels:
  - depth
  - intensity
  data:
    name: synthetic
    sensor: hdl64e
    patch:
      cube_size: 1.6
      resolution: 64
      frame: scene
      grid_factor: 1.0
      scales:
      - 1.0
      - 2.5
    keypoints:
      radius: 1.0
      min_points: 100
      min_height: 0.0
    channels:
    - depth
    - intensity
    extraction_version: 2
    trained_on:
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 0
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 1
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 2
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 3
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 4
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 5
      span:
      - 0.0
      - 1.0
    - source: datamodules.scans.synthetic.sequence.SyntheticSequence
      source_kwargs:
        sensor:
          name: hdl64e
          elevations_deg:
          - 2.0
          - 1.667
          - 1.334
          - 1.0
          - 0.667
          - 0.334
          - 0.001
          - -0.333
          - -0.666
          - -0.999
          - -1.332
          - -1.665
          - -1.999
          - -2.332
          - -2.665
          - -2.998
          - -3.332
          - -3.665
          - -3.998
          - -4.331
          - -4.665
          - -4.998
          - -5.331
          - -5.664
          - -5.997
          - -6.331
          - -6.664
          - -6.997
          - -7.33
          - -7.664
          - -7.997
          - -8.33
          - -8.83
          - -9.345
          - -9.86
          - -10.375
          - -10.891
          - -11.406
          - -11.921
          - -12.436
          - -12.951
          - -13.466
          - -13.982
          - -14.497
          - -15.012
          - -15.527
          - -16.042
          - -16.557
          - -17.073
          - -17.588
          - -18.103
          - -18.618
          - -19.133
          - -19.648
          - -20.164
          - -20.679
          - -21.194
          - -21.709
          - -22.224
          - -22.739
          - -23.255
          - -23.77
          - -24.285
          - -24.8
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
        frames: 30
        rate_hz: 10.0
        scene:
          road_half_width:
          - 3.5
          - 7.0
          sidewalk_width:
          - 2.0
          - 5.0
          curb_height:
          - 0.1
          - 0.18
          building_height:
          - 5.0
          - 22.0
          building_share: 0.65
          parked_car_share: 0.55
          tree_spacing:
          - 8.0
          - 20.0
          light_spacing:
          - 20.0
          - 35.0
          moving_cars: 2
          margin: 60.0
          foliage_scatter: 0.0
        trajectory:
          speed:
          - 6.0
          - 10.0
          weave:
          - 0.0
          - 0.5
          weave_period:
          - 5.0
          - 15.0
          tilt_deg:
          - 0.0
          - 0.5
      id: 1000
      span:
      - 0.0
      - 1.0
