# Browser test of the operator UI against `gannet sim --serve` (ui.test.mjs): headless Debian
# chromium driven by playwright-core from web/ui/node_modules. It builds web/ui/dist first.
# Skipped (exit 77), not passed, when node, web/ui/node_modules or /usr/bin/chromium is missing:
# run scripts/build-ui.sh and scripts/install-deps.sh.
include(${CMAKE_SOURCE_DIR}/web/ui/gannet_ui.cmake)

find_program(GANNET_NODE node)
if(GANNET_NODE)
  add_test(NAME browser.ui
    COMMAND ${GANNET_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/ui.test.mjs
            --gannet $<TARGET_FILE:gannet> --repo ${CMAKE_SOURCE_DIR}
            --artifacts ${CMAKE_BINARY_DIR}/test-artifacts)
  add_test(NAME browser.editor
    COMMAND ${GANNET_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/editor.test.mjs
            --gannet $<TARGET_FILE:gannet> --repo ${CMAKE_SOURCE_DIR}
            --artifacts ${CMAKE_BINARY_DIR}/test-artifacts)
  set_tests_properties(browser.editor PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  # The shore's fleet view, everything over TLS (vehicles, shore, the page and its wss feed).
  add_test(NAME browser.fleet
    COMMAND ${GANNET_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/fleet.test.mjs
            --gannet $<TARGET_FILE:gannet> --repo ${CMAKE_SOURCE_DIR}
            --artifacts ${CMAKE_BINARY_DIR}/test-artifacts)
  set_tests_properties(browser.fleet PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
  # Unit tests of UI modules in plain node, no browser: the JSON-pointer locator (plan errors
  # -> editor selection) and the current step's progress estimate.
  add_test(NAME browser.ui_units COMMAND ${GANNET_NODE} --test
           ${CMAKE_CURRENT_SOURCE_DIR}/pointer.test.mjs ${CMAKE_CURRENT_SOURCE_DIR}/step_progress.test.mjs
           ${CMAKE_CURRENT_SOURCE_DIR}/plan_model.test.mjs ${CMAKE_CURRENT_SOURCE_DIR}/frames.test.mjs)
  set_tests_properties(browser.ui_units PROPERTIES LABELS browser TIMEOUT 60)
else()
  add_test(NAME browser.ui COMMAND sh -c "echo 'SKIP: node not found'; exit 77")
endif()
set_tests_properties(browser.ui PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 400
  RUN_SERIAL TRUE)
