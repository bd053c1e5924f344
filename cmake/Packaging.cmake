# Install rules and the Debian package (CPack).
#
#   cmake --build build && (cd build && cpack -G DEB)      -> build/airhockey_<version>_amd64.deb
#
# Layout (prefix /usr): every service and tool in bin/ (airhockey, airhockey-*); the data files in
# share/airhockey/ in the repository's layout (configs/ with the profiles and the shipped policy,
# common/physics/models/, idl/, deploy/security/make-pki.sh), which config::data_root() finds from
# the programs' folder; the systemd units in lib/systemd/system/ and the environment file in
# /etc/airhockey/ (a conffile). Debian dependencies from the binaries' shared libraries
# (dpkg-shlibdeps) plus the programs the project runs (gnuplot, openssl, fastdds-tools).
include(GNUInstallDirs)

# Every executable of services/ (the airhockey command, the services and their tools).
foreach(service IN LISTS AIRHOCKEY_SERVICES)
  get_property(targets DIRECTORY ${PROJECT_SOURCE_DIR}/services/${service} PROPERTY BUILDSYSTEM_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(type ${t} TYPE)
    if(type STREQUAL "EXECUTABLE")
      install(TARGETS ${t} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT airhockey)
    endif()
  endforeach()
endforeach()
# Pre-training (common/hitting_task).
if(TARGET airhockey-pretrain)
  install(TARGETS airhockey-pretrain RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT airhockey)
endif()

set(AIRHOCKEY_DATA_DIR ${CMAKE_INSTALL_DATADIR}/airhockey)
install(DIRECTORY configs DESTINATION ${AIRHOCKEY_DATA_DIR} COMPONENT airhockey)
install(DIRECTORY common/physics/models DESTINATION ${AIRHOCKEY_DATA_DIR}/common/physics COMPONENT airhockey)
install(DIRECTORY idl DESTINATION ${AIRHOCKEY_DATA_DIR} COMPONENT airhockey FILES_MATCHING PATTERN "*.idl")
install(PROGRAMS deploy/security/make-pki.sh DESTINATION ${AIRHOCKEY_DATA_DIR}/deploy/security COMPONENT airhockey)
install(FILES deploy/systemd/airhockey@.service DESTINATION lib/systemd/system COMPONENT airhockey)
install(FILES deploy/systemd/airhockey@robot.service.d/realtime.conf
        DESTINATION lib/systemd/system/airhockey@robot.service.d COMPONENT airhockey)
install(FILES deploy/systemd/airhockey.env DESTINATION /etc/airhockey COMPONENT airhockey)
install(FILES deploy/sysctl/60-airhockey-dds.conf DESTINATION lib/sysctl.d COMPONENT airhockey)
install(FILES README.md docs/architecture.md docs/figures.md docs/deployment.md docs/monitoring.md docs/topics.md docs/campaign.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT airhockey)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME airhockey)
set(CPACK_PACKAGE_VENDOR "Air hockey robot learning lab")
set(CPACK_PACKAGE_CONTACT "Air hockey lab <airhockey@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Safe online fine-tuning of an air hockey robot: ATACOM, SAC and DDS services")
set(CPACK_PACKAGE_DESCRIPTION
    "Puck vision, state estimation, ATACOM safety, PA10 reset sequencing, an episodic SAC learner, a campaign coordinator and a simulator, as services over DDS (Fast DDS), with the launcher, monitoring tools, systemd units and the DDS Security scripts.")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# Programs run by the project, not linked: the report's pictures, the PKI script, the discovery server.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "gnuplot-nox | gnuplot, openssl, fastdds-tools")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# The environment file is the site's: an upgrade keeps the edited one.
file(WRITE ${CMAKE_BINARY_DIR}/debian/conffiles "/etc/airhockey/airhockey.env\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_BINARY_DIR}/debian/conffiles)
set(CPACK_STRIP_FILES ON)
include(CPack)
