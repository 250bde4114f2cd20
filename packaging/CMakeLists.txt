# Debian packages (CPack DEB, one per component) and the files of the firmware's service.
#
#   cmake --build BUILD && (cd BUILD && cpack -G DEB)
#
#   endless-fw    (component fw)   /usr/bin/endless-fw, /lib/systemd/system/endless-fw.service,
#                                  /etc/endless/endless.conf (a conffile), docs/flashing.md
#   endless-tools (component host) /usr/bin/endless, the host CLI (native builds only)
#   endless-dev   (component dev)  headers, static libraries, LCM type files, CMake package
#                                  (find_package(endless))
# The top level puts every install() without a COMPONENT into one of these
# (CMAKE_INSTALL_DEFAULT_COMPONENT_NAME per subdirectory). A cross build (preset arm64)
# makes arm64 packages; tests/system/packaging checks the contents (dpkg -c) and the unit
# (systemd-analyze verify).
if(TARGET endless-fw)
  install(FILES endless-fw.service DESTINATION /lib/systemd/system COMPONENT fw)
  install(FILES endless.conf DESTINATION /etc/endless COMPONENT fw)
  install(FILES ${PROJECT_SOURCE_DIR}/docs/flashing.md DESTINATION share/doc/endless-fw COMPONENT fw)
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME endless)
set(CPACK_PACKAGE_VENDOR "endless")
set(CPACK_PACKAGE_CONTACT "endless maintainers <maintainers@users.noreply.endless.example>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Firmware and host tools for cable-driven parallel robots")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)

set(endless_components dev)
if(TARGET endless-fw)
  list(PREPEND endless_components fw)
endif()
if(TARGET endless)
  list(APPEND endless_components host)
endif()
set(CPACK_COMPONENTS_ALL ${endless_components})

# Debian's architecture name of the target (a cross build must not take the host's)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE amd64)
endif()

set(CPACK_DEBIAN_FW_PACKAGE_NAME endless-fw)
set(CPACK_DEBIAN_FW_DESCRIPTION "endless-fw: the control loop of an endless cable robot
 Runs the robot image written by `endless pack` against CiA 402 drives on SocketCAN buses
 and publishes telemetry over LCM; started by endless-fw.service, configured in
 /etc/endless/endless.conf.")
set(CPACK_DEBIAN_FW_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_SOURCE_DIR}/conffiles)
set(CPACK_DEBIAN_HOST_PACKAGE_NAME endless-tools)
set(CPACK_DEBIAN_HOST_DESCRIPTION "endless: host tools for endless cable robots
 Workspace, force distribution and interference analysis, robot images (pack, inspect),
 the drive simulator and the telemetry monitor.")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME endless-dev)
set(CPACK_DEBIAN_DEV_DESCRIPTION "endless: headers, static libraries and CMake package
 The portable C core (model, kinematics, force distribution in f64, f32 and Q16.16), the
 robot image parser and the LCM message types; find_package(endless).")

if(CMAKE_CROSSCOMPILING)
  # dpkg-shlibdeps needs the target's libraries installed, which a cross build does not
  # have (docs/flashing.md): the run-time dependencies of endless-fw, by hand
  set(CPACK_DEBIAN_FW_PACKAGE_DEPENDS "libc6 (>= 2.34)")
  if(ENDLESS_WITH_LCM)
    string(APPEND CPACK_DEBIAN_FW_PACKAGE_DEPENDS ", liblcm1 (>= 1.3.1)")
  endif()
else()
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
endif()

include(CPack)
