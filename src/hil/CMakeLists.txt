# The CAN rig: the executive's end of the buses (CiA 402 master, F/T sensor driver, lockstep
# clock) behind the rig interface. Knows no experiment (no validation dependency).
add_library(dockhil_hil can_rig.cpp)
add_library(dockhil::hil ALIAS dockhil_hil)
target_include_directories(dockhil_hil PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_hil PUBLIC dockhil_rig dockhil_io dockhil_config PRIVATE dockhil_options)
