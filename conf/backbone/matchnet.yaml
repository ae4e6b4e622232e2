# MatchNet's feature tower (Han et al. 2015): 4096-d descriptor.
name: matchnet   # zoo.registry.BACKBONES
