# The in-process rig: the plant model behind the rig interface, in simulated time.
add_library(dockhil_sim plant_rig.cpp)
add_library(dockhil::sim ALIAS dockhil_sim)
target_include_directories(dockhil_sim PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_sim PUBLIC dockhil_rig dockhil_plant PRIVATE dockhil_options)
