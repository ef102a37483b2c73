add_subdirectory(plant)
add_subdirectory(signal)
add_subdirectory(experiment)
