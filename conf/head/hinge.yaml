# Hinge embedding: the backbone's last conv replaced by fc layers -> 256-d; score = -distance.
name: hinge   # zoo.registry.HEADS
hidden: [512]
dim: 256
margin: 1.0
