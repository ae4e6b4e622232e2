# ResNet-8 as in DroNet (Loquercio et al. 2018), with a 1x1 conv to a 256-d descriptor.
_target_: zoo.backbones.resnet8.ResNet8
out_channels: 64
