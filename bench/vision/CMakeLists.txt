# bench/vision: observe() latency of rendered, projected and captured (replaying PNG and MJPEG
# recordings), the detector alone, and rendered frames per second with 1 and 2 threads (each its
# own GL context).
add_executable(vision_bench vision_bench.cpp)
target_link_libraries(vision_bench PRIVATE calfree_rendered_impl calfree_projected_impl
                      calfree_captured_impl calfree_bullet_pa10_impl
                      benchmark::benchmark Threads::Threads)
calfree_warnings(vision_bench)
