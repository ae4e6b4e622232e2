# MatchNet's feature tower (Han et al. 2015): 4096-d descriptor, batch-normalised per channel for the metric head.
name: matchnet   # zoo.registry.BACKBONES
