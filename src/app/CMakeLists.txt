# What the three programs share (app_common.h), including where they find their configuration:
# --config, $DOCKHIL_CONFIG, the build tree's checkout, the installed reference (docs/install.md).
# The installed reference is compiled in from the install prefix, and as a path relative to the
# installed executable's directory (so an installation under another --prefix finds its own); no
# checkout path goes into a program.
file(RELATIVE_PATH dockhil_bindir_to_configdir "${CMAKE_INSTALL_FULL_BINDIR}" "${DOCKHIL_INSTALL_FULL_CONFIGDIR}")
add_library(dockhil_app_common STATIC app_common.cpp)
target_link_libraries(dockhil_app_common PUBLIC dockhil_config dockhil_io dockhil_model dockhil_contact PRIVATE dockhil_options)
target_compile_definitions(dockhil_app_common PRIVATE
                           DOCKHIL_INSTALLED_CONFIG="${DOCKHIL_INSTALL_FULL_CONFIGDIR}/validation.yaml"
                           DOCKHIL_BINDIR_TO_CONFIGDIR="${dockhil_bindir_to_configdir}")

add_executable(dockhil main.cpp command_sender.cpp identify_cmd.cpp calibrate_cmd.cpp overlay_yaml.cpp scenario_cmd.cpp)
target_link_libraries(dockhil PRIVATE dockhil_app_common dockhil_validation dockhil_ident dockhil_hil dockhil_command_auth dockhil_command_wire dockhil_lcmtypes dockhil_options)
target_compile_definitions(dockhil PRIVATE DOCKHIL_VERSION="${PROJECT_VERSION}")
set_target_properties(dockhil PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# dockhil-vrig's drive report (vrig_watch.h): a library so that test_vrig follows it over sessions.
add_library(dockhil_vrig_watch STATIC vrig_watch.cpp)
target_include_directories(dockhil_vrig_watch PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dockhil_vrig_watch PUBLIC dockhil_vrig dockhil_config dockhil_io dockhil_model PRIVATE dockhil_options)

add_executable(dockhil-vrig vrig_main.cpp)
target_link_libraries(dockhil-vrig PRIVATE dockhil_app_common dockhil_vrig_watch dockhil_vrig dockhil_config dockhil_validation dockhil_options)
set_target_properties(dockhil-vrig PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# dockhild's command thread (raw LCM bytes -> decodeCommand -> CommandVerifier -> executive) and
# the helper-thread failure report: a library so that test_command_listener runs them.
add_library(dockhil_daemon_commands STATIC command_listener.cpp thread_failure.cpp)
target_include_directories(dockhil_daemon_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dockhil_daemon_commands PUBLIC dockhil_exec dockhil_command_wire dockhil_lcmtypes PRIVATE dockhil_options)

add_executable(dockhild dockhild_main.cpp daemon_support.cpp)
target_link_libraries(dockhild PRIVATE dockhil_app_common dockhil_exec dockhil_hil dockhil_validation dockhil_telemetry dockhil_daemon_commands dockhil_options)
target_include_directories(dockhild PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(dockhild PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# The build tree's marker beside the programs: the checkout's reference config, for running
# build/<preset>/dockhil without --config. A file in the build tree, never installed.
file(GENERATE OUTPUT "$<TARGET_FILE_DIR:dockhil>/dockhil-build-tree-config.txt"
     CONTENT "${PROJECT_SOURCE_DIR}/config/validation.yaml\n")
