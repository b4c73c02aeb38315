# bench/: Google Benchmark programs for the hot parts.
find_package(benchmark REQUIRED)
