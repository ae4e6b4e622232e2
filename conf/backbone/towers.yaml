# One tower per scale of a multi-scale patch (zoo/models/backbones/towers.py), trained jointly; needs two or more
# scales, as the default's [1, 2.5] (1.6 + 4 m). Another tower: backbone.tower.name=resnet8.
name: towers     # zoo.registry.BACKBONES
tower:           # a backbone's config, as in conf/backbone/ (here the DenseNet's defaults)
  name: densenet
