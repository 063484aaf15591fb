# The web app in headless Chromium (Selenium), against this build's daemon. Screenshots are
# kept in build/test-artifacts/web. Debian's Python modules belong to /usr/bin/python3.
add_test(NAME web.browser
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.py $<TARGET_FILE:granulard>
                 ${CMAKE_BINARY_DIR}/test-artifacts/web)
# 118-136 s alone at a load of 11, 198 s in the parallel quick suite at 17: room for ASan.
set_tests_properties(web.browser PROPERTIES LABELS "e2e;browser" TIMEOUT 600)

# Trajectories read back by ASE (extended XYZ) and MDAnalysis (LAMMPS dump), Debian's packages.
add_test(NAME web.readers
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/readers_test.py $<TARGET_FILE:granulard>
                 ${CMAKE_BINARY_DIR}/test-artifacts/readers)
set_tests_properties(web.readers PROPERTIES LABELS "e2e;readers" TIMEOUT 300)
