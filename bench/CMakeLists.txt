# bench/: Google Benchmark programs for the hot parts, one folder per module.
find_package(benchmark REQUIRED)
calfree_add_subdirs()
