# Learned metric: concat -> fc 1024-512-512-256-2, softmax cross-entropy; score = logit difference (ranks as P(match)).
name: metric  # zoo.registry.HEADS
hidden: [1024, 512, 512, 256]
