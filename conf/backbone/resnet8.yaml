# ResNet-8 as in DroNet (Loquercio et al. 2018), with a 1x1 conv to a 256-d descriptor.
name: resnet8    # zoo.registry.BACKBONES
out_channels: 64
