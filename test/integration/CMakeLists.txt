dockhil_add_test(NAME test_validation SOURCES test_validation.cpp LIBS dockhil::validation LABELS integration)

# The command line: bad flags and bad config keys give exit status 2 and a message naming them.
# rig_case_collide finds two --case values whose rig fingerprints collide (FNV-1a).
add_executable(rig_case_collide rig_case_collide.cpp)
target_link_libraries(rig_case_collide PRIVATE dockhil_config dockhil_options)
add_test(NAME cli_errors COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors.sh $<TARGET_FILE:dockhil>
         $<TARGET_FILE:rig_case_collide>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_errors PROPERTIES LABELS "integration")

# ---- CAN tooling: CAN database check and vcan smoke test (docs/vcan.md) ------------------------
# dbc_cantools loads config/dockhil.dbc with cantools from the venv of tools/setup.sh and checks it
# against byte-exact frames of the F/T protocol and the CANopen PDOs. A missing venv fails the test
# (with the reason), it is never skipped.
set(DOCKHIL_VENV_PYTHON "/opt/dockhil/venv/bin/python" CACHE FILEPATH
    "Python of the tooling venv (cantools), made by tools/setup.sh")
if(NOT EXISTS "${DOCKHIL_VENV_PYTHON}")
  message(WARNING "DOCKHIL_VENV_PYTHON=${DOCKHIL_VENV_PYTHON} does not exist: run tools/setup.sh "
                  "(or set -DDOCKHIL_VENV_PYTHON=...); the test dbc_cantools will fail until then")
endif()
add_test(NAME dbc_cantools
         COMMAND sh -c "if [ ! -x \"$0\" ]; then echo \"dbc_cantools: $0 not found: run tools/setup.sh (makes the venv with cantools) or configure with -DDOCKHIL_VENV_PYTHON=/path/to/python\" >&2; exit 1; fi; exec \"$0\" \"$1\""
                 "${DOCKHIL_VENV_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/test_dbc.py"
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(dbc_cantools PROPERTIES LABELS "integration")
# The vendor F/T DBCs (config/robotous_rft.dbc, ati_netcanoem.dbc, canopen_ft.dbc) decoded by
# cantools against hand-made frames (docs/ft-sensors.md), and against dockhil's encoders and
# driver on random samples (ft_frames_tool).
add_executable(ft_frames_tool ft_frames_tool.cpp)
target_link_libraries(ft_frames_tool PRIVATE dockhil_io dockhil_options)
add_test(NAME dbc_ft_profiles
         COMMAND sh -c "if [ ! -x \"$0\" ]; then echo \"dbc_ft_profiles: $0 not found: run tools/setup.sh\" >&2; exit 1; fi; exec \"$0\" \"$1\" \"$2\""
                 "${DOCKHIL_VENV_PYTHON}" "${CMAKE_CURRENT_SOURCE_DIR}/test_ft_dbc.py" $<TARGET_FILE:ft_frames_tool>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(dbc_ft_profiles PROPERTIES LABELS "integration")
# vcan_smoke needs vcan0..vcan5: tools/test.sh runs the label vcan inside tools/with-vcan.sh.
# Elsewhere, with no vcan interface at all, it reports itself skipped (exit 77).
add_test(NAME vcan_smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan_smoke.sh
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vcan_smoke PROPERTIES LABELS "vcan" SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
# tools/vcan-tests.sh's two groups hold every vcan test once; its and with-vcan.sh's CLI errors.
add_test(NAME vcan_groups COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/vcan_groups.sh ${PROJECT_BINARY_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(vcan_groups PROPERTIES LABELS "integration" TIMEOUT 120)
# ---- end of CAN tooling ------------------------------------------------------------------------

# lcm-spy on this OS: the launcher finds the jars and Java loads lcm.spy.Spy with the types.
if(DOCKHIL_LCM_JAVA)
  add_test(NAME lcm_spy_check COMMAND bash ${PROJECT_SOURCE_DIR}/tools/lcm-spy.sh --build-dir ${PROJECT_BINARY_DIR} --check
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(lcm_spy_check PROPERTIES LABELS "integration")
endif()

# dockhild / dockhil-vrig / dockhil command: bad flags, config values and key files refused.
add_test(NAME daemon_cli_errors
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/daemon_cli_errors.sh $<TARGET_FILE:dockhild>
                 $<TARGET_FILE:dockhil-vrig> $<TARGET_FILE:dockhil>
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(daemon_cli_errors PROPERTIES LABELS "integration")

# The installed tree (docs/install.md): cmake --install into a temporary prefix; the installed
# dockhil validate finds the installed reference config from anywhere, the systemd unit names
# installed paths, no installed program holds the checkout's path; the installed campaign driver
# runs a two-run campaign on the installed dockhil (about 3 s more).
add_test(NAME install_tree
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_tree.sh ${CMAKE_COMMAND} ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR} ${CMAKE_CXX_COMPILER} $<IF:$<BOOL:${DOCKHIL_SANITIZE}>,ON,OFF>
                 $<IF:$<BOOL:${DOCKHIL_LCM_JAVA}>,ON,OFF> ${DOCKHIL_VENV_PYTHON}
         WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
set_tests_properties(install_tree PROPERTIES LABELS "integration" TIMEOUT 300)

# tools/log_check.py against logs the real Publisher wrote (write_telemetry_log): the complete
# log passes, a copy with a message removed is caught as a seq gap, and as a listener's log the
# removed message is reported missed.
add_executable(write_telemetry_log write_telemetry_log.cpp)
target_link_libraries(write_telemetry_log PRIVATE dockhil_telemetry dockhil_options)
add_test(NAME log_check
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_log_check.py $<TARGET_FILE:write_telemetry_log>
                 ${PROJECT_SOURCE_DIR}/tools/log_check.py ${PROJECT_BINARY_DIR}/lcmtypes/python
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(log_check PROPERTIES LABELS "integration")

# tools/plot_log.py on the same logs: counts, gaps and the four PNGs (test_plot_log.py).
add_test(NAME plot_log
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_log.py $<TARGET_FILE:write_telemetry_log>
                 ${PROJECT_SOURCE_DIR}/tools/plot_log.py ${PROJECT_BINARY_DIR}/lcmtypes/python
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(plot_log PROPERTIES LABELS "integration")

# The soak: an hour of simulated time against the in-memory virtual rig (DOCKHIL_SOAK_S to change
# it): flat memory, no fault, no lost sample or message.
dockhil_add_test(NAME test_soak SOURCES test_soak.cpp
                 LIBS dockhil::exec dockhil::hil dockhil::vrig dockhil::telemetry dockhil::validation LABELS integration)
# The longest host test (~100 s): a fresh build tree has no CTestCostData.txt, and without a cost
# ctest -j2 started it 56th of 59, so the host suite lasted as long as the soak plus what ran
# before it (147 s in CI); started first it runs beside the others.
set_tests_properties(test_soak PROPERTIES COST 1000)

# The command wire format and MAC against lcm-gen's Python types and Python's hmac module
# (test_command_wire.py through command_wire_tool): interoperability with code that is not ours.
add_executable(command_wire_tool command_wire_tool.cpp)
target_link_libraries(command_wire_tool PRIVATE dockhil_command_wire dockhil_options)
add_test(NAME command_wire_python
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_command_wire.py $<TARGET_FILE:command_wire_tool>
                 ${PROJECT_BINARY_DIR}/lcmtypes/python
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(command_wire_python PROPERTIES LABELS "integration")

# Campaign mode (tools/campaign.py, docs/campaigns.md). campaign: grid expansion against grids
# written out by hand, Monte Carlo samples against the distributions' CDFs and the documented
# generator, bad campaign files / refused --set keys / unreachable scheduler, and each figure
# against the same run made with the dockhil CLI (about 25 s here). campaign_dask: one small
# campaign (8 validation runs) locally and on a Dask LocalCluster (2 worker processes), the
# per-run JSON and the summaries compared byte for byte (about 12 s). Label "campaign" for both.
add_test(NAME campaign
         COMMAND ${DOCKHIL_VENV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_campaign.py $<TARGET_FILE:dockhil> ${PROJECT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(campaign PROPERTIES LABELS "integration;campaign" TIMEOUT 120)
add_test(NAME campaign_dask
         COMMAND ${DOCKHIL_VENV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_campaign.py $<TARGET_FILE:dockhil> ${PROJECT_SOURCE_DIR} --dask
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(campaign_dask PROPERTIES LABELS "integration;campaign;dask" TIMEOUT 120)

# tools/plot_scenario.py's legend labels by the JSON's backend (test_plot_scenario.py): a HIL run
# (in process) says "measured", the rig-less multibody reference "contact force (multibody
# reference)" and never "measured" (one seed-001 run of each, about 3 s).
add_test(NAME plot_scenario_labels
         COMMAND ${DOCKHIL_VENV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_scenario.py $<TARGET_FILE:dockhil> ${PROJECT_SOURCE_DIR}
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(plot_scenario_labels PROPERTIES LABELS "integration" TIMEOUT 60)
