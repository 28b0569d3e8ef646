# Geometric contact between the docking mechanisms (FCL). Pure like the model: no I/O but the
# start-up loading of mesh and URDF files; FCL stays private (its headers are heavy templates).
# The FCL primitive-distance dispatch (fcl_distance.h) shared with the executive's interference
# check: a private header for the targets that link FCL themselves (never under include/, never a
# PUBLIC or INTERFACE dependency of a library; test/unit/include_rules.sh).
add_library(dockhil_contact_fcl INTERFACE)
target_include_directories(dockhil_contact_fcl INTERFACE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dockhil_contact_fcl INTERFACE fcl)

add_library(dockhil_contact geometric_contact.cpp mesh_io.cpp capture_latch.cpp compliant_mount.cpp interference_standin.cpp)
add_library(dockhil::contact ALIAS dockhil_contact)
target_include_directories(dockhil_contact PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_include_directories(dockhil_contact SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(dockhil_contact PUBLIC dockhil_types Eigen3::Eigen PRIVATE dockhil_contact_fcl ${urdfdom_LIBRARIES} dockhil_urdf_capture dockhil_options)
