# The client's layers and executable, once a kernel width (core/CMakeLists.txt):
# dtracer_client (eight lanes) and, with DTRACER_AVX512, dtracer_client_avx512
# (sixteen), which dtracer_client execs on a CPU with AVX-512 (client/main.cpp).
function(dtracer_client_layers suffix)
  # session: the client's state and frame logic without the socket (RENDER /
  # MINIMA in, blocks out); the client, the tests, the fuzzer and
  # dtracer_accuracy drive it.
  dtracer_layer(client_session${suffix} session/client_session.cpp session/scene_store.cpp)
  target_link_libraries(dtracer_client_session${suffix} PUBLIC dtracer::render${suffix}
                                                               dtracer::protocol)

  # net: the client's socket, Asio, synchronous: HELLO, scene, INIT, RENDER loop.
  dtracer_layer(client_net${suffix} net/render_client.cpp net/outgoing_batch.h)
  target_link_libraries(dtracer_client_net${suffix} PUBLIC dtracer::client_session${suffix}
                                                           Boost::thread Threads::Threads)

  add_executable(dtracer_client${suffix} main.cpp)
  target_link_libraries(dtracer_client${suffix} PRIVATE dtracer::client_net${suffix} CLI11::CLI11)
  install(TARGETS dtracer_client${suffix} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          COMPONENT client)
endfunction()

dtracer_client_layers("")
if(DTRACER_AVX512)
  dtracer_client_layers(_avx512)
endif()
dtracer_add_kernel_tests(session/client_session_test.cpp session/scene_store_test.cpp)
dtracer_add_tests(net/render_client_test.cpp net/outgoing_batch_test.cpp)
