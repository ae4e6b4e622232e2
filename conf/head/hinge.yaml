# Hinge embedding: the backbone's last conv replaced by fc layers -> 256-d; score = -distance.
_target_: zoo.heads.hinge.HingeHead
hidden: [512]
dim: 256
margin: 1.0
