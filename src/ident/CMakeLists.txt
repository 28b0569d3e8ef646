# Identification of the platform (dockhil identify, issue 9): the bounded excitation, the
# frequency-response fit, the session on the executive (any rig; in process: sim).
add_library(dockhil_ident excitation.cpp fit.cpp identify.cpp reversal.cpp)
add_library(dockhil::ident ALIAS dockhil_ident)
target_include_directories(dockhil_ident PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_ident PUBLIC dockhil_exec dockhil_sim dockhil_config nlohmann_json::nlohmann_json PRIVATE dockhil_options dockhil_text_format)
