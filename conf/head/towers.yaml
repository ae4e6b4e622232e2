# One head per tower of backbone=towers, each with its own loss; score = the towers' scores summed (an
# ensemble of one model per cube, trained in one run): backbone=towers head=towers 'data.patch.scales=[1,1.5]'
name: towers  # zoo.registry.HEADS
head:         # a head's config, as in conf/head/ (here the metric head's defaults)
  name: metric
