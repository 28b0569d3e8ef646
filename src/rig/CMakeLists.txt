# The executive's hardware boundary: the rig interface, its plain data and the sensor rules
# every rig applies (model/types.h only: no physics, no bus).
add_library(dockhil_rig rig.cpp)
add_library(dockhil::rig ALIAS dockhil_rig)
target_include_directories(dockhil_rig PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_rig PUBLIC Eigen3::Eigen PRIVATE dockhil_options)
