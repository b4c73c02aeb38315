calfree_vision_test(captured_test
  LINK calfree_captured_impl calfree_rendered_impl opencv_imgcodecs opencv_videoio Threads::Threads)

# the captured cameras held to the vision contract (calfree conformance) over the MJPEG streams
# of `calfree twin`
add_test(NAME calfree.conformance.captured
         COMMAND ${PROJECT_SOURCE_DIR}/tests/support/conformance_twin.sh $<TARGET_FILE:calfree>
                 ${PROJECT_SOURCE_DIR}/configs captured)
math(EXPR captured_conformance_timeout "300 * ${CALFREE_TEST_TIME_SCALE}")
set_tests_properties(calfree.conformance.captured
                     PROPERTIES TIMEOUT ${captured_conformance_timeout})
