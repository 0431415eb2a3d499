# Install rules and the .deb (CPack). The layout is Debian's for prefix /usr:
#   /usr/bin/{embertd,embert-sim,embert}
#   /usr/share/embert/models/embert-small, /usr/share/embert/assets (class meshes)
#   /usr/lib/systemd/system/{embertd,embert-sim}.service, /usr/lib/sysusers.d/embert.conf
#   /etc/embert/{embertd,embert-sim}.json (conffiles), /usr/share/doc/embert
# The units and configs in deploy/ name these paths. `cmake --build BUILD --target package`
# builds, then writes BUILD/embert_<version>_<arch>.deb; `cpack --config BUILD/CPackConfig.cmake`
# only packs what is built. The package is always laid out for /usr, whatever CMAKE_INSTALL_PREFIX.
include(GNUInstallDirs)

if(NOT CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  message(STATUS "CMAKE_INSTALL_PREFIX is ${CMAKE_INSTALL_PREFIX}: the systemd units and the configs "
                 "in /etc/embert name /usr paths (the .deb is laid out for /usr either way)")
endif()

set(EMBERT_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/embert)
install(TARGETS embertd embert-sim embert RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/embert-small DESTINATION ${EMBERT_INSTALL_DATADIR}/models)
if(EMBERT_WITH_RENDERING)
  install(DIRECTORY ${EMBERT_RENDER_ASSET_DIR}/ DESTINATION ${EMBERT_INSTALL_DATADIR}/assets)
endif()
install(FILES ${PROJECT_SOURCE_DIR}/deploy/embertd.service ${PROJECT_SOURCE_DIR}/deploy/embert-sim.service
        DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/embert.sysusers DESTINATION lib/sysusers.d RENAME embert.conf)
# absolute: /etc, not <prefix>/etc (CPack's DEB generator stages absolute paths as they are)
set(EMBERT_CONFFILES /etc/embert/embertd.json /etc/embert/embert-sim.json)
install(FILES ${PROJECT_SOURCE_DIR}/deploy/embertd.json ${PROJECT_SOURCE_DIR}/deploy/embert-sim.json
        DESTINATION /etc/embert)
file(GLOB EMBERT_DOCS ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/CHANGELOG.md ${EMBERT_DOCS}
        DESTINATION ${CMAKE_INSTALL_DOCDIR})

# dpkg's control files: the conffiles list and the maintainer scripts
list(JOIN EMBERT_CONFFILES "\n" EMBERT_CONFFILES_TEXT)
file(WRITE ${CMAKE_BINARY_DIR}/deb/conffiles "${EMBERT_CONFFILES_TEXT}\n")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME embert)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "EmBERT maintainers <embert@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "EmBERT agent service: inference server, simulator worker and client")
string(CONCAT CPACK_PACKAGE_DESCRIPTION
       "embertd serves an EmBERT model over gRPC with sessions and batching; embert-sim serve hosts "
       "rendered ALFRED and procedural episodes; embert runs, evaluates and inspects them. Ships the "
       "small bundled model, systemd units for both daemons and their configs in /etc/embert.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_STRIP_FILES ON)
# the libraries the programs link, found by dpkg-shlibdeps; libEGL loads Mesa's
# surfaceless driver (llvmpipe) at run time, which no link names
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libegl-mesa0, libgl1-mesa-dri, passwd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_BINARY_DIR}/deb/conffiles ${PROJECT_SOURCE_DIR}/cmake/deb/postinst ${PROJECT_SOURCE_DIR}/cmake/deb/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
