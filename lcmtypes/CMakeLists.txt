# LCM message types of the dockhil telemetry and command channels (package dockhil_lcm).
# lcm-gen runs at build time; everything it produces goes to the build tree:
#   ${CMAKE_CURRENT_BINARY_DIR}/cpp/dockhil_lcm/*.hpp     C++11 headers (target dockhil::lcmtypes)
#   ${CMAKE_CURRENT_BINARY_DIR}/python/dockhil_lcm/*.py   Python types (tools/plot_log.py)
#   ${CMAKE_CURRENT_BINARY_DIR}/dockhil_lcmtypes.jar      Java types (lcm-spy, tools/lcm-spy.sh)
# and is installed (docs/install.md) to include/dockhil_lcm/, ${DOCKHIL_INSTALL_PYTHONDIR}/dockhil_lcm/
# (share/dockhil/python) and share/java/dockhil_lcmtypes.jar.

# Debian's lcm.pc requires glib-2.0 and gthread-2.0, but liblcm-dev does not depend on
# libglib2.0-dev: without it pkg-config rejects lcm altogether.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM IMPORTED_TARGET lcm)
if(NOT LCM_FOUND)
  message(FATAL_ERROR "pkg-config cannot resolve 'lcm'. On Debian install liblcm-dev and "
                      "libglib2.0-dev (lcm.pc requires glib-2.0/gthread-2.0).")
endif()
find_program(LCM_GEN_EXECUTABLE lcm-gen REQUIRED)

set(DOCKHIL_LCM_TYPES
    state_t
    spacecraft_state_t
    wrench_t
    platform_t
    loop_stats_t
    event_t
    command_t)
set(DOCKHIL_LCM_PACKAGE dockhil_lcm)

set(lcm_sources "")
set(cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(py_dir ${CMAKE_CURRENT_BINARY_DIR}/python)
set(java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
set(cpp_outputs "")
set(py_outputs ${py_dir}/${DOCKHIL_LCM_PACKAGE}/__init__.py)
set(java_outputs "")
foreach(type IN LISTS DOCKHIL_LCM_TYPES)
  list(APPEND lcm_sources ${CMAKE_CURRENT_SOURCE_DIR}/${type}.lcm)
  list(APPEND cpp_outputs ${cpp_dir}/${DOCKHIL_LCM_PACKAGE}/${type}.hpp)
  list(APPEND py_outputs ${py_dir}/${DOCKHIL_LCM_PACKAGE}/${type}.py)
  list(APPEND java_outputs ${java_dir}/${DOCKHIL_LCM_PACKAGE}/${type}.java)
endforeach()

# C++ ------------------------------------------------------------------------------------------
add_custom_command(
  OUTPUT ${cpp_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${cpp_dir}
  COMMAND ${LCM_GEN_EXECUTABLE} -x --cpp-std c++11 --cpp-hpath ${cpp_dir} ${lcm_sources}
  DEPENDS ${lcm_sources}
  COMMENT "lcm-gen: C++ types of ${DOCKHIL_LCM_PACKAGE}"
  VERBATIM)
add_custom_target(dockhil_lcmtypes_cpp ALL DEPENDS ${cpp_outputs})

add_library(dockhil_lcmtypes INTERFACE)
add_library(dockhil::lcmtypes ALIAS dockhil_lcmtypes)
# SYSTEM: the generated code is not held to the project's warning flags.
target_include_directories(dockhil_lcmtypes SYSTEM INTERFACE ${cpp_dir})
target_link_libraries(dockhil_lcmtypes INTERFACE PkgConfig::LCM)
add_dependencies(dockhil_lcmtypes dockhil_lcmtypes_cpp)
install(FILES ${cpp_outputs} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${DOCKHIL_LCM_PACKAGE})

# Python ---------------------------------------------------------------------------------------
# The package directory is recreated so that lcm-gen writes a fresh __init__.py (it only
# appends to an existing one).
add_custom_command(
  OUTPUT ${py_outputs}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${py_dir}/${DOCKHIL_LCM_PACKAGE}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${py_dir}
  COMMAND ${LCM_GEN_EXECUTABLE} -p --ppath ${py_dir} ${lcm_sources}
  DEPENDS ${lcm_sources}
  COMMENT "lcm-gen: Python types of ${DOCKHIL_LCM_PACKAGE}"
  VERBATIM)
add_custom_target(dockhil_lcmtypes_py ALL DEPENDS ${py_outputs})
install(FILES ${py_outputs} DESTINATION ${DOCKHIL_INSTALL_PYTHONDIR}/${DOCKHIL_LCM_PACKAGE})

# Java (for lcm-spy) ---------------------------------------------------------------------------
find_package(Java COMPONENTS Development QUIET)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
set(java_possible OFF)
if(Java_JAVAC_EXECUTABLE AND Java_JAR_EXECUTABLE AND LCM_JAR)
  set(java_possible ON)
endif()
option(DOCKHIL_LCM_JAVA "Build the Java LCM types jar for lcm-spy (needs javac, jar, lcm.jar)"
       ${java_possible})

if(DOCKHIL_LCM_JAVA)
  if(NOT java_possible)
    message(FATAL_ERROR "DOCKHIL_LCM_JAVA=ON needs javac and jar (default-jdk-headless) and "
                        "/usr/share/java/lcm.jar (liblcm-java)")
  endif()
  set(classes_dir ${CMAKE_CURRENT_BINARY_DIR}/java-classes)
  set(types_jar ${CMAKE_CURRENT_BINARY_DIR}/dockhil_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${types_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${java_dir} ${classes_dir}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${java_dir} ${classes_dir}
    COMMAND ${LCM_GEN_EXECUTABLE} -j --jpath ${java_dir} ${lcm_sources}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -encoding UTF-8 -cp ${LCM_JAR} -d ${classes_dir}
            ${java_outputs}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${types_jar} -C ${classes_dir} .
    DEPENDS ${lcm_sources}
    COMMENT "lcm-gen + javac: ${types_jar}"
    VERBATIM)
  add_custom_target(dockhil_lcmtypes_jar ALL DEPENDS ${types_jar})
  install(FILES ${types_jar} DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
  message(STATUS "dockhil: LCM types jar for lcm-spy: ${types_jar}")
else()
  message(STATUS "dockhil: LCM types jar disabled (javac/jar/lcm.jar not found or "
                 "DOCKHIL_LCM_JAVA=OFF)")
endif()
