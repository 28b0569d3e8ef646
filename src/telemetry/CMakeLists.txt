# The plain telemetry records (include/dockhil/telemetry/records.h): header-only, no LCM. What the
# executive fills each tick and the publisher turns into LCM messages.
add_library(dockhil_records INTERFACE)
add_library(dockhil::records ALIAS dockhil_records)
target_include_directories(dockhil_records INTERFACE ${PROJECT_SOURCE_DIR}/include)

# LCM telemetry of the real-time executive: SPSC hand-off rings, the publisher thread and its
# complete log file.
add_library(dockhil_telemetry publisher.cpp)
add_library(dockhil::telemetry ALIAS dockhil_telemetry)
target_include_directories(dockhil_telemetry PUBLIC ${PROJECT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)
target_link_libraries(dockhil_telemetry PUBLIC dockhil_records dockhil_lcmtypes Threads::Threads
                      PRIVATE dockhil_options)

# Synthetic telemetry at a fixed rate, for lcm-spy / lcm-logger / tools/plot_log.py without a rig.
add_executable(dockhil-telemetry-demo telemetry_demo.cpp)
target_link_libraries(dockhil-telemetry-demo PRIVATE dockhil_telemetry dockhil_options)
set_target_properties(dockhil-telemetry-demo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

