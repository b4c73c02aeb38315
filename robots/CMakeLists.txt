# robots/: robot backends, each a plugin, and the robot models.
add_subdirectory(mock)
