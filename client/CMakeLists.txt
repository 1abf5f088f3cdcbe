# net: the client's socket, Asio, synchronous: HELLO, scene, INIT, RENDER loop.
dtracer_layer(client_net net/render_client.cpp)
target_link_libraries(dtracer_client_net PUBLIC dtracer::render dtracer::protocol Boost::thread
                                                Threads::Threads)
dtracer_add_tests(net/render_client_test.cpp)

add_executable(dtracer_client main.cpp)
target_link_libraries(dtracer_client PRIVATE dtracer::client_net CLI11::CLI11)
