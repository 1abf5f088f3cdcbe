# The layers under the processes, in dependency order (each folder's header
# comments say what it holds; docs/architecture.md has the map).

# util: errors, the sRGB curve, atomic file writes, TCP keepalive, SHA-256, the Asio include,
# the CPU check for the kernel's target.
dtracer_layer(util util/atomic_file.cpp util/cpu_features.cpp util/keepalive.cpp util/sha256.cpp)
target_link_libraries(dtracer_util PUBLIC OpenSSL::Crypto)
dtracer_add_tests(util/cpu_features_test.cpp util/keepalive_test.cpp util/sha256_test.cpp
                  util/srgb_test.cpp)

# scene: the flat arrays the thesis ships, cameras and camera paths, validation.
dtracer_layer(scene scene/camera_path.cpp scene/scene_validate.cpp)
target_link_libraries(dtracer_scene PUBLIC dtracer::util glm::glm)
dtracer_add_tests(scene/camera_path_test.cpp)

# frame: what one frame is: its parameters, its block grid, block pixels, the assembled image,
# the error estimate.
dtracer_layer(frame frame/frame_image.cpp frame/error_estimate.cpp)
target_link_libraries(dtracer_frame PUBLIC dtracer::scene)
dtracer_add_tests(frame/block_grid_test.cpp frame/error_estimate_test.cpp)

# adaptive: the thesis's pilot metrics and minima, the Student-t and half-buffer stops, the
# time-limited allocation.
dtracer_layer(adaptive adaptive/adaptive.cpp adaptive/allocation.cpp)
target_link_libraries(dtracer_adaptive PUBLIC dtracer::frame Boost::headers)
dtracer_add_tests(adaptive/allocation_test.cpp)
dtracer_add_kernel_tests(adaptive/adaptive_test.cpp)  # AdaptiveRenderer on the kernel

# protocol: the sans-IO line/payload codec, typed messages, payload packing
# (zstd), scene <-> messages.
dtracer_layer(protocol protocol/protocol.cpp protocol/payload_packing.cpp protocol/scene_codec.cpp)
target_link_libraries(dtracer_protocol PUBLIC dtracer::frame PRIVATE PkgConfig::ZSTD)
dtracer_add_tests(protocol/protocol_test.cpp protocol/payload_packing_test.cpp
                  protocol/scene_codec_test.cpp)

# The kernel's layers, built once a width (CMakeLists.txt, DTRACER_AVX512):
# dtracer_sampling and dtracer_render with eight lanes (x86-64-v3),
# dtracer_sampling_avx512 and dtracer_render_avx512 with sixteen (x86-64-v4).
# DTRACER_KERNEL_LANES is public: whatever includes the kernel's headers is
# built for one width.
function(dtracer_kernel_layers suffix lanes options)
  # sampling: per-(seed, pixel, sample) numbers, warps with their pdfs, discrete CDFs.
  dtracer_layer(sampling${suffix} sampling/pixel_sampler.cpp sampling/warps.cpp
                sampling/discrete_cdf.cpp)
  target_link_libraries(dtracer_sampling${suffix} PUBLIC glm::glm)
  target_compile_definitions(dtracer_sampling${suffix} PUBLIC DTRACER_KERNEL_LANES=${lanes})
  target_compile_options(dtracer_sampling${suffix} PRIVATE ${options})

  # render: the kernel (Embree scene, packets, Phong, lights, Whitted, path
  # tracing) and the adaptive block renderer.
  dtracer_layer(render${suffix} render/trace_scene.cpp render/phong.cpp render/area_lights.cpp
                render/light_selection.cpp render/material_table.cpp render/face_table.cpp
                render/surface.cpp render/texture.cpp render/whitted.cpp render/path_tracer.cpp
                render/render.cpp render/adaptive_render.cpp render/camera_packets.cpp)
  target_link_libraries(dtracer_render${suffix} PUBLIC dtracer::sampling${suffix} dtracer::frame
                                                       dtracer::adaptive embree)
  target_compile_options(dtracer_render${suffix} PRIVATE ${options})
endfunction()

dtracer_kernel_layers("" 8 "${DTRACER_KERNEL_OPTIONS}")
if(DTRACER_AVX512)
  dtracer_kernel_layers(_avx512 16 "${DTRACER_KERNEL_AVX512_OPTIONS}")
endif()
dtracer_add_kernel_tests(sampling/pixel_sampler_test.cpp sampling/rng_test.cpp sampling/warps_test.cpp
                         render/phong_test.cpp render/texture_test.cpp render/material_table_test.cpp
                         render/whitted_test.cpp render/path_tracer_test.cpp
                         render/light_selection_test.cpp render/surface_test.cpp
                         render/trace_scene_test.cpp render/camera_packets_test.cpp
                         render/render_test.cpp)

if(DTRACER_SERVER)
  # image: frames as EXR / PNG / BMP files through OpenImageIO.
  dtracer_layer(image image/image_io.cpp)
  target_link_libraries(dtracer_image PUBLIC dtracer::frame PkgConfig::OIIO)

  # loader: 3DS through assimp, the config grammar, diffuse maps through OpenImageIO.
  dtracer_layer(loader loader/scene_loader.cpp loader/scene_config.cpp loader/texture_loader.cpp)
  target_link_libraries(dtracer_loader PUBLIC dtracer::scene assimp::assimp PkgConfig::OIIO)
  dtracer_add_tests(loader/scene_loader_test.cpp loader/scene_config_test.cpp)
endif()
