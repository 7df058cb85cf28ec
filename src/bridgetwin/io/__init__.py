"""Point cloud, mesh, axis and template files."""
