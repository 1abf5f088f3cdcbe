# farm: one frame's block scheduling (no sockets), the Asio network thread, one connection per
# client, local client processes.
dtracer_layer(farm farm/block_scheduler.cpp farm/link.cpp farm/render_server.cpp
              farm/local_clients.cpp)
target_link_libraries(dtracer_farm PUBLIC dtracer::protocol dtracer::adaptive Boost::thread
                                          Boost::chrono Threads::Threads)
dtracer_add_tests(farm/block_scheduler_test.cpp farm/link_test.cpp)

# app: the command line, headless frames and sequences.
dtracer_layer(app app/background_writer.cpp app/server_cli.cpp app/sequence.cpp)
target_link_libraries(dtracer_app PUBLIC dtracer::farm dtracer::image CLI11::CLI11)
dtracer_add_tests(app/background_writer_test.cpp app/sequence_test.cpp)

# display: the GLFW + OpenGL 3.3 + Dear ImGui window on the UI thread.
dtracer_layer(display display/animation.cpp display/app.cpp display/block_queue.cpp
              display/camera.cpp display/export.cpp display/frame_view.cpp display/frames.cpp
              display/input.cpp display/interactive.cpp display/layout.cpp display/panel.cpp
              display/script.cpp display/settings.cpp display/window.cpp)
target_link_libraries(dtracer_display PUBLIC dtracer::app dtracer::loader glfw OpenGL::GL
                                             PkgConfig::IMGUI ${CMAKE_DL_LIBS})

add_executable(dtracer_server main.cpp)
target_link_libraries(dtracer_server PRIVATE dtracer::display dtracer::app dtracer::loader)
install(TARGETS dtracer_server RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT server)
