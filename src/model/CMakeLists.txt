# Pure, deterministic model libraries: no I/O, no allocation in their per-tick methods.

# The small shared value types (model/types.h: poses, wrenches, leg vectors, F/T samples),
# header-only and Eigen only, so that the bus protocols (dockhil::io) use them without the physics.
add_library(dockhil_types INTERFACE)
add_library(dockhil::types ALIAS dockhil_types)
target_include_directories(dockhil_types INTERFACE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_types INTERFACE Eigen3::Eigen)

add_library(dockhil_dynamics spacecraft_dynamics.cpp)
add_library(dockhil::dynamics ALIAS dockhil_dynamics)
target_include_directories(dockhil_dynamics PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_dynamics PUBLIC dockhil_types Eigen3::Eigen
                      PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial dockhil_options)

add_library(dockhil_kinematics stewart.cpp stewart_urdf.cpp)
add_library(dockhil::kinematics ALIAS dockhil_kinematics)
target_include_directories(dockhil_kinematics PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_include_directories(dockhil_kinematics SYSTEM PRIVATE ${urdfdom_INCLUDE_DIRS})
target_link_libraries(dockhil_kinematics PUBLIC dockhil_types Eigen3::Eigen PRIVATE ${urdfdom_LIBRARIES} dockhil_urdf_capture dockhil_options)

add_library(dockhil_compensation compensation.cpp online_trim.cpp lost_motion.cpp)
add_library(dockhil::compensation ALIAS dockhil_compensation)
target_include_directories(dockhil_compensation PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_compensation PUBLIC dockhil_types Eigen3::Eigen PRIVATE dockhil_options)

add_library(dockhil_plant plant.cpp leg_effects.cpp sensor_mount.cpp)
add_library(dockhil::plant ALIAS dockhil_plant)
target_include_directories(dockhil_plant PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_plant PUBLIC dockhil_types dockhil_kinematics dockhil_contact Eigen3::Eigen PRIVATE dockhil_options)

# The rig-less multibody reference (multibody.h): the two bodies and the geometric contact together.
add_library(dockhil_multibody multibody.cpp)
add_library(dockhil::multibody ALIAS dockhil_multibody)
target_include_directories(dockhil_multibody PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(dockhil_multibody PUBLIC dockhil_types dockhil_dynamics dockhil_contact Eigen3::Eigen PRIVATE dockhil_options)

add_library(dockhil_model INTERFACE)
add_library(dockhil::model ALIAS dockhil_model)
target_link_libraries(dockhil_model INTERFACE dockhil_dynamics dockhil_kinematics dockhil_compensation dockhil_plant dockhil_multibody)
