# MatchNet's feature tower (Han et al. 2015): 4096-d descriptor.
_target_: zoo.backbones.matchnet.MatchNet
