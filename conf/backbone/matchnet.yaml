# MatchNet's feature tower (Han et al. 2015): 4096-d descriptor, batch-normalised for the metric head.
name: matchnet   # zoo.registry.BACKBONES
