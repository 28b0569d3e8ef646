dockhil_add_test(NAME test_dynamics SOURCES test_dynamics.cpp LIBS dockhil::dynamics ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_stewart SOURCES test_stewart.cpp LIBS dockhil::kinematics ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_compensation SOURCES test_compensation.cpp LIBS dockhil::compensation ALLOC_COUNTER LABELS unit)
# The online trim (issue 9 item 4): against a hand-built lagging contact (analytic apparent damping).
dockhil_add_test(NAME test_online_trim SOURCES test_online_trim.cpp LIBS dockhil::compensation dockhil::config ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_lost_motion SOURCES test_lost_motion.cpp LIBS dockhil::compensation dockhil::config ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_plant SOURCES test_plant.cpp LIBS dockhil::plant dockhil::compensation LABELS unit)
dockhil_add_test(NAME test_leg_effects SOURCES test_leg_effects.cpp LIBS dockhil::plant LABELS unit)
# Geometric contact (FCL) against Hertz theory, cone geometry, conservation and symmetry.
dockhil_add_test(NAME test_contact SOURCES test_contact.cpp LIBS dockhil::contact ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_capture_latch SOURCES test_capture_latch.cpp LIBS dockhil::contact ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_compliant_mount SOURCES test_compliant_mount.cpp LIBS dockhil::plant dockhil::sim ALLOC_COUNTER LABELS unit)
# The plant with the geometric contact selected against the spring-rebound device.
dockhil_add_test(NAME test_contact_plant SOURCES test_contact_plant.cpp LIBS dockhil::plant LABELS unit)
# Scenario files (loading, figures) and the runner against the seed-002 validation run.
dockhil_add_test(NAME test_contact_scenario SOURCES test_contact_scenario.cpp LIBS dockhil::validation LABELS unit)
dockhil_add_test(NAME test_capture_dwell SOURCES test_capture_dwell.cpp LIBS dockhil::validation LABELS unit ALLOC_COUNTER)
dockhil_add_test(NAME test_stop_phases SOURCES test_stop_phases.cpp LIBS dockhil::validation LABELS unit)
# Interference check of commanded poses (FCL capsules and cylinders) in the safety monitor.
dockhil_add_test(NAME test_contact_interference SOURCES test_contact_interference.cpp LIBS dockhil::exec dockhil::validation ALLOC_COUNTER LABELS unit)
# The platform URDF's <collision> as the interference check takes it: leg cylinders along the
# prismatic axis and between the joint centres, collision on links the check does not take.
dockhil_add_test(NAME test_urdf_collision SOURCES test_urdf_collision.cpp LIBS dockhil::config dockhil::kinematics dockhil::exec LABELS unit)
dockhil_add_test(NAME test_config SOURCES test_config.cpp LIBS dockhil::config LABELS unit)
dockhil_add_test(NAME test_analysis SOURCES test_analysis.cpp LIBS dockhil::validation LABELS unit)
dockhil_add_test(NAME test_can_port SOURCES test_can_port.cpp LIBS dockhil::io ALLOC_COUNTER LABELS unit)
# The CAN record: candump lines built by hand, ring overflow counted, no allocation when pushing.
dockhil_add_test(NAME test_can_record SOURCES test_can_record.cpp LIBS dockhil::io dockhil_daemon_commands ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_ft_sensor SOURCES test_ft_sensor.cpp LIBS dockhil::io ALLOC_COUNTER LABELS unit)
# The vendor F/T profiles: hand-made frames, and each profile over the virtual rig.
dockhil_add_test(NAME test_ft_profiles SOURCES test_ft_profiles.cpp LIBS dockhil::io dockhil::config dockhil::hil dockhil::vrig dockhil::validation ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_bus_load SOURCES test_bus_load.cpp LIBS dockhil::io LABELS unit)
dockhil_add_test(NAME test_canopen SOURCES test_canopen.cpp LIBS dockhil::io LABELS unit)
# The CiA 402 master (io) against the emulated drives of the virtual rig (vrig).
dockhil_add_test(NAME test_cia402 SOURCES test_cia402.cpp LIBS dockhil::io dockhil::vrig ALLOC_COUNTER LABELS unit)
# EDS/DCF parser and drive profiles (io) against hand-written files, the master and the emulated drive.
dockhil_add_test(NAME test_eds SOURCES test_eds.cpp LIBS dockhil::io dockhil::vrig dockhil::config LABELS unit)
# The same parser against python-canopen's EDS import (an independent parser), on both files.
add_executable(eds_dump eds_dump.cpp)
target_link_libraries(eds_dump PRIVATE dockhil::io dockhil_options)
if(NOT DEFINED DOCKHIL_VENV_PYTHON)
  set(DOCKHIL_VENV_PYTHON "/opt/dockhil/venv/bin/python")
endif()
add_test(NAME eds_crosscheck
         COMMAND ${DOCKHIL_VENV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/eds_crosscheck.py $<TARGET_FILE:eds_dump>
                 ${PROJECT_SOURCE_DIR}/config/dockhil_emulated_drive.eds:33 ${PROJECT_SOURCE_DIR}/test/assets/eds/acme_servo.dcf:3)
set_tests_properties(eds_crosscheck PROPERTIES LABELS "unit")
# dockhil-vrig --nodes: a list naming no configured drive is refused (exit 2) with the reason.
add_test(NAME vrig_nodes_flag
         COMMAND sh -c "for a in 9 3-2 x 1,,2; do out=$($0 --nodes $a 2>&1); rc=$?; [ $rc -eq 2 ] || { echo \"--nodes $a: exit $rc: $out\"; exit 1; }; echo \"$out\" | grep -q -- \"--nodes $a: \" || { echo \"--nodes $a: $out\"; exit 1; }; echo \"$out\"; done"
                 $<TARGET_FILE:dockhil-vrig>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vrig_nodes_flag PROPERTIES LABELS "unit")
# A drive fault for a leg --nodes leaves to another drive is refused (it could not act).
add_test(NAME vrig_nodes_fault
         COMMAND sh -c "out=$($0 --nodes 2-6 --fault drive-emcy@0.5:1 2>&1); rc=$?; [ $rc -eq 2 ] && echo \"$out\" | grep -q 'leg 1 is not emulated by this rig (--nodes 2-6)' || { echo \"exit $rc: $out\"; exit 1; }"
                 $<TARGET_FILE:dockhil-vrig>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vrig_nodes_fault PROPERTIES LABELS "unit")
dockhil_add_test(NAME test_vrig SOURCES test_vrig.cpp LIBS dockhil::vrig dockhil::hil dockhil::validation dockhil_vrig_watch LABELS integration)
dockhil_add_test(NAME test_records SOURCES test_records.cpp LIBS dockhil::records LABELS unit)
dockhil_add_test(NAME test_telemetry SOURCES test_telemetry.cpp LIBS dockhil::telemetry ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_command_auth SOURCES test_command_auth.cpp LIBS dockhil::command_auth ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_command_wire SOURCES test_command_wire.cpp LIBS dockhil::command_wire dockhil::lcmtypes LABELS unit)
# dockhild's command thread over LCM memq:// (raw bytes -> decoder -> verifier -> target), its
# thread-failure path, and the config's command keys.
dockhil_add_test(NAME test_command_listener SOURCES test_command_listener.cpp LIBS dockhil_daemon_commands LABELS unit)
# What the fuzz harnesses found in LCM's generated decoders, and the guard (test/fuzz/lcm_guard.h).
dockhil_add_test(NAME test_lcm_decode_findings SOURCES test_lcm_decode_findings.cpp LIBS dockhil::lcmtypes LABELS unit)
dockhil_add_test(NAME test_executive SOURCES test_executive.cpp LIBS dockhil::exec dockhil::hil dockhil::vrig dockhil::validation ALLOC_COUNTER LABELS integration)
# The safety monitor against hand-computed references, and its faults through the CAN rig.
dockhil_add_test(NAME test_safety SOURCES test_safety.cpp LIBS dockhil::exec dockhil::hil dockhil::vrig LABELS unit)
# Leg acceleration/jerk differences over a fixed window at several loop rates (analytic signals).
dockhil_add_test(NAME test_leg_differences SOURCES test_leg_differences.cpp LIBS dockhil::exec ALLOC_COUNTER LABELS unit)
dockhil_add_test(NAME test_loop_runner SOURCES test_loop_runner.cpp LIBS dockhil::exec dockhil::validation dockhil::vrig ALLOC_COUNTER LABELS unit)
# dockhil identify against the true plant (only the test reads it), refusals before the session.
dockhil_add_test(NAME test_ident SOURCES test_ident.cpp LIBS dockhil::ident LABELS unit)
dockhil_add_test(NAME test_calibrate SOURCES test_calibrate.cpp LIBS dockhil::validation dockhil::ident LABELS unit)

# The model includes only model headers; io only io headers and model/types.h.
add_test(NAME include_rules COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/include_rules.sh WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(include_rules PROPERTIES LABELS "unit")
# The rig-less multibody reference (issue 10): Hertz impact of two free bodies and momentum conservation.
dockhil_add_test(NAME test_multibody SOURCES test_multibody.cpp LIBS dockhil::multibody dockhil::validation LABELS unit)
