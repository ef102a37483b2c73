add_subdirectory(plant)
add_subdirectory(signal)
add_subdirectory(experiment)
add_subdirectory(control)
