# config/: the files installed as they are (telemand.yaml, urdf/, scenarios/; see the top-level
# CMakeLists.txt) and the reader of every YAML input (reader/).
add_subdirectory(reader)
