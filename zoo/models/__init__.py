"""The trainable side: backbones and heads (by name in `zoo.registry`), the LightningModule that joins them
(`module`), its hard negatives (`mining`), metrics, precision, checkpoints and training callbacks."""
