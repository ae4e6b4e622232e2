"""LiDAR descriptor zoo: learn, compare and deploy local feature descriptors for 3D LiDAR scans.

`from zoo import Descriptor` is the public interface (see `zoo.descriptors.base`)."""
from zoo.descriptors import Descriptor, Features, Matches

__all__ = ["Descriptor", "Features", "Matches"]
