calfree_add_subdirs()
