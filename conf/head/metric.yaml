# Learned metric: concat -> fc 1024-512-512-256-2, softmax cross-entropy; score = P(match).
_target_: zoo.heads.metric.MetricHead
hidden: [1024, 512, 512, 256]
