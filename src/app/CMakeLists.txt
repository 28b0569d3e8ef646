add_executable(dockhil main.cpp command_sender.cpp app_common.cpp)
target_link_libraries(dockhil PRIVATE dockhil_validation dockhil_hil dockhil_command_auth dockhil_lcmtypes dockhil_options)
target_compile_definitions(dockhil PRIVATE DOCKHIL_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/validation.yaml"
                                           DOCKHIL_VERSION="${PROJECT_VERSION}")
set_target_properties(dockhil PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(dockhil-vrig vrig_main.cpp app_common.cpp)
target_link_libraries(dockhil-vrig PRIVATE dockhil_vrig dockhil_config dockhil_options)
target_compile_definitions(dockhil-vrig PRIVATE DOCKHIL_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/validation.yaml")
set_target_properties(dockhil-vrig PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_executable(dockhild dockhild_main.cpp daemon_support.cpp app_common.cpp)
target_link_libraries(dockhild PRIVATE dockhil_exec dockhil_hil dockhil_validation dockhil_telemetry dockhil_options)
target_include_directories(dockhild PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dockhild PRIVATE DOCKHIL_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/config/validation.yaml")
set_target_properties(dockhild PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
