# robots/: robot backends, each a plugin in a folder of its own (mock, bullet_pa10, serial), and
# models/ (URDF).
calfree_add_subdirs()
