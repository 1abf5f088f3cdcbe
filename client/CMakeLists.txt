# session: the client's state and frame logic without the socket (RENDER /
# MINIMA in, blocks out); the client, the tests, the fuzzer and
# dtracer_accuracy drive it.
dtracer_layer(client_session session/client_session.cpp session/scene_store.cpp)
target_link_libraries(dtracer_client_session PUBLIC dtracer::render dtracer::protocol)
dtracer_add_tests(session/client_session_test.cpp session/scene_store_test.cpp)

# net: the client's socket, Asio, synchronous: HELLO, scene, INIT, RENDER loop.
dtracer_layer(client_net net/render_client.cpp net/outgoing_batch.h)
target_link_libraries(dtracer_client_net PUBLIC dtracer::client_session Boost::thread
                                                Threads::Threads)
dtracer_add_tests(net/render_client_test.cpp net/outgoing_batch_test.cpp)

add_executable(dtracer_client main.cpp)
target_link_libraries(dtracer_client PRIVATE dtracer::client_net CLI11::CLI11)
install(TARGETS dtracer_client RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT client)
