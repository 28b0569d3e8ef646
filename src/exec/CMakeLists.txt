# The real-time executive: state machine, safety, the loop runner, loop statistics, real-time
# set-up. It runs rigs through dockhil::rig and never knows which one (no hil, sim, vrig or
# validation dependency).
add_library(dockhil_exec executive.cpp safety.cpp loop_timing.cpp loop_runner.cpp realtime.cpp)
add_library(dockhil::exec ALIAS dockhil_exec)
target_include_directories(dockhil_exec PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_exec PUBLIC dockhil_rig dockhil_config dockhil_core dockhil_records dockhil_command_auth
                      PRIVATE dockhil_options)

# HMAC-SHA256 command authentication: standard library and POSIX only, so a command-sending
# tool links it without the executive.
add_library(dockhil_command_auth sha256.cpp command_auth.cpp)
add_library(dockhil::command_auth ALIAS dockhil_command_auth)
target_include_directories(dockhil_command_auth PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_command_auth PRIVATE dockhil_options)
