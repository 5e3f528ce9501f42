# twomr_robot: the TWOMR. Parameters and presets, the RobotModel interface, the model assembled from
# subsystem bond graphs (motor, gear, wheel, body, yaw) and the independent Newton–Euler model.
add_library(twomr_robot
  src/bond_graph_contact.cpp
  src/contact.cpp
  src/newton_euler_contact.cpp
  src/newton_euler.cpp
  src/robot_factory.cpp
  src/robot_kernels.cpp
  src/controller.cpp
  src/kinematics.cpp
  src/robot_params.cpp
  src/twomr_bond_graph.cpp
  src/world.cpp)
target_include_directories(twomr_robot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(twomr_robot PUBLIC twomr_bondgraph twomr_ode PRIVATE Eigen3::Eigen twomr_ode_fixed_size_kernels)
