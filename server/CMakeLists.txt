add_subdirectory(core)
add_subdirectory(msg)
add_subdirectory(app)
