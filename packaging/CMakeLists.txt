# What `cmake --install` puts on a machine, and the Debian packages made from
# it (scripts/package.sh): dtracer-client for a render node (the program, the
# systemd unit dtracer-client@.service, its launcher and an example
# environment file) and dtracer-server (the display server). The programs'
# own install() rules are beside their targets.
# Debian's place for a package's documents: /usr/share/doc/PACKAGE.
set(CLIENT_DOCDIR ${CMAKE_INSTALL_DATAROOTDIR}/doc/dtracer-client)
set(CLIENT_FULL_DOCDIR ${CMAKE_INSTALL_PREFIX}/${CLIENT_DOCDIR})
configure_file(dtracer-client@.service.in dtracer-client@.service @ONLY)
configure_file(dtracer-client-node.in dtracer-client-node @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dtracer-client@.service
        DESTINATION lib/systemd/system COMPONENT client)
install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/dtracer-client-node
        DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/dtracer COMPONENT client)
install(FILES client.env.example ${PROJECT_SOURCE_DIR}/docs/farm.md
        DESTINATION ${CLIENT_DOCDIR} COMPONENT client)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME dtracer)
set(CPACK_PACKAGE_CONTACT "dtracer developers")
# The unit and the launcher name paths under the install prefix (/usr for
# packages: scripts/package.sh).
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# Depends from the libraries the programs link (dpkg-shlibdeps): the client's
# are Embree's and the C++ runtime's, no window or image libraries.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION graphics)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)

set(CPACK_DEBIAN_CLIENT_PACKAGE_NAME dtracer-client)
string(CONCAT CPACK_COMPONENT_CLIENT_DESCRIPTION
       "dtracer render node: compute client and systemd unit\n"
       "dtracer_client receives a scene from a dtracer_server and renders image blocks. "
       "dtracer-client@PROFILE.service keeps one reconnecting client per core connected to "
       "the server named in /etc/dtracer/client-PROFILE.env.")
set(CPACK_DEBIAN_CLIENT_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/postinst ${CMAKE_CURRENT_SOURCE_DIR}/debian/prerm
    ${CMAKE_CURRENT_SOURCE_DIR}/debian/postrm)
set(CPACK_COMPONENTS_ALL client)
if(DTRACER_SERVER)
  set(CPACK_DEBIAN_SERVER_PACKAGE_NAME dtracer-server)
  # --local-clients starts dtracer_client from beside the server.
  set(CPACK_DEBIAN_SERVER_PACKAGE_RECOMMENDS dtracer-client)
  string(CONCAT CPACK_COMPONENT_SERVER_DESCRIPTION
         "dtracer display server\n"
         "dtracer_server loads a 3DS scene and its config, ships it to dtracer clients over "
         "TCP and assembles the frames they render, in a window or headless to EXR/PNG/BMP.")
  list(APPEND CPACK_COMPONENTS_ALL server)
endif()
include(CPack)
