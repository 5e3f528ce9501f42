# The simulation layer, one library per stage. Each depends only on the ones above it in this list,
# and nothing here depends on protocol/, render/ or server/, except the two at the end, which sit
# on top of the layers (scene meets render; twomr-sim is a program):
#   core       what every layer shares to read input: InputError, the field-path JSON reader,
#              the number formatter and the nearest-name hints
#   ode        OdeSystem, Integrator (CVODE behind RAII) and its fixed-size kernels, DaeSystem and
#              IdaIntegrator (IDA)
#   bondgraph  the bond-graph engine: graph, causality, exchange format, compiled plan
#   robot      TWOMR parameters and presets, RobotModel, the bond-graph builders, Newton–Euler
#   scenario   Simulation (many robots on one clock), ThreadPool, scenario files
#   scene      simulations as render tracks (header only; for the programs that draw)
#   cli        twomr-sim: scenario files run without the server
add_subdirectory(core)
add_subdirectory(ode)
add_subdirectory(bondgraph)
add_subdirectory(robot)
add_subdirectory(scenario)
add_subdirectory(scene)
add_subdirectory(cli)
