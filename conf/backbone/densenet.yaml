# The paper's DenseNet tower: 256-d descriptor, the smallest backbone.
name: densenet   # zoo.registry.BACKBONES
stem_channels: 16
growth_rate: 4
block_layers: 2
bottleneck_channels: 4
dropout: 0.2
stem_stride: 1   # 2: the second stem conv at stride 2 instead of the first avg-pool (about half the FLOPs)
