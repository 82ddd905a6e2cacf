"""Geometry only, no physics: objects, meshes, MJCF and contact candidates."""
