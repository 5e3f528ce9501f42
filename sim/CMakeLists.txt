# The simulation layer, one library per stage. Each depends only on the ones above it in this list,
# and nothing here depends on protocol/, render/ or server/ (twomr-sim, a program, is the exception):
#   core       user-input errors shared by every layer
#   ode        OdeSystem, Integrator (CVODE behind RAII), the dense CVODE kernels
#   bondgraph  the bond-graph engine: graph, causality, exchange format, compiled plan
#   robot      TWOMR parameters and presets, RobotModel, the bond-graph builders, Newton–Euler
#   scenario   Simulation (many robots on one clock), ThreadPool, scenario files
#   cli        twomr-sim: scenario files run without the server
add_subdirectory(core)
add_subdirectory(ode)
add_subdirectory(bondgraph)
add_subdirectory(robot)
add_subdirectory(scenario)
add_subdirectory(cli)
