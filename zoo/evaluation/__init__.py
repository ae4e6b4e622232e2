"""The paper's evaluations and beyond, through the `Descriptor` interface: the data they run on (`data`), the
methods compared (`methods`), pair observations, object alignment, whole-scan registration."""
