# Private, header-only: urdfdom's console messages captured during a parse (common/urdf_capture.h),
# for the targets that parse URDF files (kinematics, contact). Never a PUBLIC dependency.
add_library(dockhil_urdf_capture INTERFACE)
target_include_directories(dockhil_urdf_capture INTERFACE ${PROJECT_SOURCE_DIR}/src)
# Private, header-only: printf-style formatting into a whole std::string (common/text_format.h),
# for the writers of files whose fields are user-given (identify's and calibrate's YAML).
add_library(dockhil_text_format INTERFACE)
target_include_directories(dockhil_text_format INTERFACE ${PROJECT_SOURCE_DIR}/src)

add_subdirectory(contact)
add_subdirectory(model)
add_subdirectory(config)
add_subdirectory(core)
add_subdirectory(rig)
add_subdirectory(sim)
add_subdirectory(validation)
add_subdirectory(ident)
add_subdirectory(io)
add_subdirectory(vrig)
add_subdirectory(hil)
add_subdirectory(exec)
add_subdirectory(telemetry)
add_subdirectory(app)
