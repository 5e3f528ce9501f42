# One suite per sim library, each in the folder named after it.
add_subdirectory(core)
add_subdirectory(ode)
add_subdirectory(bondgraph)
add_subdirectory(robot)
add_subdirectory(scenario)
add_subdirectory(cli)
add_subdirectory(scene)
