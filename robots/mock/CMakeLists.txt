calfree_add_plugin(mock SOURCES mock_robot.cpp)
