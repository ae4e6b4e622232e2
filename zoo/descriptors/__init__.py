"""Descriptors behind one interface, `Descriptor` (`base`): trained checkpoints (`learned`), several side by
side (`ensemble`) and the handcrafted baselines (`handcrafted`), with the all-pairs matching (`matching`)
and the inference graph (`inference`) they share. Importing the package registers each kind with
`Descriptor`, whose factories (`Descriptor.load`, `Descriptor.handcrafted`) build them by kind."""
from zoo.descriptors import ensemble, handcrafted, learned  # noqa: F401  (each registers its kind)
from zoo.descriptors.base import Descriptor, Features, Matches

__all__ = ["Descriptor", "Features", "Matches"]
