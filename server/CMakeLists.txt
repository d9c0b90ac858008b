add_subdirectory(core)
add_subdirectory(msg)
add_subdirectory(sim)
add_subdirectory(app)
