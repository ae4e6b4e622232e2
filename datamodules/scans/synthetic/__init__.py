"""The built-in LiDAR simulator: procedural street scenes ray-cast with Open3D."""
