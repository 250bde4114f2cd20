# The Debian packages of this tree (packaging/, cpack -G DEB) and scripts/flash. Both run in
# native and cross (preset arm64) trees: they only use host tools (cpack, dpkg-deb,
# systemd-analyze), never the target's programs.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(endless_deb_arch arm64)
else()
  set(endless_deb_arch amd64)
endif()
find_program(ENDLESS_SYSTEMD_ANALYZE systemd-analyze)
find_program(ENDLESS_DPKG_DEB dpkg-deb)
if(TARGET endless-fw AND ENDLESS_SYSTEMD_ANALYZE AND ENDLESS_DPKG_DEB)
  add_test(NAME packaging.deb
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check-deb.sh ${PROJECT_BINARY_DIR} ${endless_deb_arch})
  set_tests_properties(packaging.deb PROPERTIES LABELS "packaging" TIMEOUT 300)
endif()
if(ENDLESS_DPKG_DEB)
  add_test(NAME flash.dry-run COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/flash.sh ${PROJECT_SOURCE_DIR})
  set_tests_properties(flash.dry-run PROPERTIES LABELS "packaging" TIMEOUT 120)
endif()
