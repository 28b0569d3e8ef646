# The virtual rig: emulated CiA 402 drives (on the actuator model), platform mechanics and F/T
# sensor behind CAN ports.
add_library(dockhil_vrig virtual_rig.cpp emulated_drive.cpp)
add_library(dockhil::vrig ALIAS dockhil_vrig)
target_include_directories(dockhil_vrig PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_vrig PUBLIC dockhil_io dockhil_config dockhil_model PRIVATE dockhil_options)
