# The seed-002 experiment and its metrics, on top of the executive (any rig; in process: sim).
add_library(dockhil_validation analysis.cpp validation_run.cpp calibrate.cpp scenario.cpp scenario_multibody.cpp)
add_library(dockhil::validation ALIAS dockhil_validation)
target_include_directories(dockhil_validation PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_validation PUBLIC dockhil_exec dockhil_sim dockhil_config dockhil_multibody nlohmann_json::nlohmann_json PRIVATE dockhil_options dockhil_text_format)
