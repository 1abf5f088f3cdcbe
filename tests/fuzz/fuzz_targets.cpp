#include "tests/fuzz/fuzz_targets.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <optional>
#include <set>

#include "client/session/client_session.h"
#include "core/adaptive/adaptive.h"
#include "core/loader/scene_config.h"
#include "core/loader/scene_loader.h"
#include "core/protocol/scene_codec.h"
#include "core/render/area_lights.h"
#include "core/render/trace_scene.h"
#include "core/scene/camera_ray.h"
#include "core/scene/scene_validate.h"
#include "core/util/error.h"
#include "tests/support/test_scenes.h"

namespace dtracer {
namespace {

using protocol::Code;
using protocol::Message;
using protocol::MessageParser;
using protocol::PeerError;
using protocol::ProtocolError;

// ---- Findings ----

bool g_throw_findings = false;

std::set<std::string, std::less<>> ignored_from_environment() {
  std::set<std::string, std::less<>> ids;
  const char* list = std::getenv("DTRACER_FUZZ_IGNORE");
  std::string_view rest = list != nullptr ? list : "";
  while (!rest.empty()) {
    const size_t comma = std::min(rest.find(','), rest.size());
    if (comma > 0) ids.emplace(rest.substr(0, comma));
    rest.remove_prefix(std::min(comma + 1, rest.size()));
  }
  return ids;
}

std::set<std::string, std::less<>>& ignored_findings() {
  static std::set<std::string, std::less<>> ids = ignored_from_environment();
  return ids;
}

void finding(std::string_view id, const std::string& what) {
  if (finding_ignored(id)) return;
  const std::string text = "fuzz finding [" + std::string(id) + "]: " + what;
  if (g_throw_findings) throw FuzzFinding(text);
  std::fprintf(stderr, "%s\n", text.c_str());
  std::abort();  // libFuzzer saves the input and prints the stack
}

// `what` is a literal so that the check costs nothing when it holds.
void expect(bool ok, std::string_view id, const char* what) {
  if (!ok) finding(id, what);
}

// ---- Shared checks ----

bool finite(const glm::vec2& v) {
  return std::isfinite(v.x) && std::isfinite(v.y);
}
bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// A 5xx the code would send back must be one line that fits the default
// limit and reads back as the same code.
void check_error_reply(const ProtocolError& error) {
  expect(protocol::is_error(error.reply()), "error-reply-code", "ProtocolError::reply() is no 5xx");
  const std::string line = protocol::format(protocol::make_error(error));
  expect(line.size() <= protocol::Limits{}.max_line + 1, "error-reply-too-long",
         "the 5xx line is longer than the default line limit");
  MessageParser parser;
  parser.feed(line);
  std::optional<Message> back = parser.next();
  expect(back && back->code == error.reply(), "error-reply-unreadable",
         "the 5xx line does not read back as its code");
}

// ---- Decoded scenes ----

void check_vertex_arrays(const Scene& s, const DecodeLimits& limits) {
  const size_t n = s.vertices.size();
  expect(n <= limits.max_vertices, "decode-limit", "more vertices than the limit");
  expect(std::all_of(s.vertices.begin(), s.vertices.end(), [](auto& v) { return finite(v); }),
         "decode-nonfinite", "a vertex is not finite");
  expect(s.vertex_normals.empty() || s.vertex_normals.size() == n, "decode-count",
         "vertex normal count differs from vertex count");
  expect(std::all_of(s.vertex_normals.begin(), s.vertex_normals.end(),
                     [](auto& v) { return finite(v); }),
         "decode-nonfinite", "a vertex normal is not finite");
  expect(s.texcoords.empty() || s.texcoords.size() == n, "decode-count",
         "texcoord count differs from vertex count");
  expect(std::all_of(s.texcoords.begin(), s.texcoords.end(), [](auto& v) { return finite(v); }),
         "decode-nonfinite", "a texcoord is not finite");
}

void check_face_arrays(const Scene& s, const DecodeLimits& limits) {
  const size_t m = s.faces.size();
  expect(m <= limits.max_faces, "decode-limit", "more faces than the limit");
  for (const glm::uvec3& f : s.faces)
    expect(f.x < s.vertices.size() && f.y < s.vertices.size() && f.z < s.vertices.size(),
           "decode-index", "a face names a vertex out of range");
  expect(s.face_normals.size() == m && s.face_materials.size() == m, "decode-count",
         "face normal or face material count differs from face count");
  expect(
      std::all_of(s.face_normals.begin(), s.face_normals.end(), [](auto& v) { return finite(v); }),
      "decode-nonfinite", "a face normal is not finite");
  for (uint32_t material : s.face_materials)
    expect(material < s.materials.size(), "decode-index", "a face names a material out of range");
  expect(s.face_smooth.empty() || s.face_smooth.size() == m, "decode-count",
         "face smooth count differs from face count");
  for (uint8_t smooth : s.face_smooth) {
    expect(smooth <= 1, "decode-flag", "a face smooth flag is neither 0 nor 1");
    expect(smooth == 0 || !s.vertex_normals.empty(), "decode-smooth",
           "a smooth face without vertex normals");
  }
}

void check_materials_and_lights(const Scene& s, const DecodeLimits& limits) {
  expect(s.materials.size() <= limits.max_materials, "decode-limit", "too many materials");
  for (const Material& m : s.materials) {
    expect(material_problem(m).empty(), "decode-material", "a material is out of range");
    expect(m.texture >= -1 && m.texture < static_cast<int64_t>(s.textures.size()), "decode-index",
           "a material names a texture out of range");
    expect(m.texture < 0 || !s.texcoords.empty(), "decode-texcoords",
           "a textured material without texcoords");
  }
  expect(s.lights.size() <= limits.max_lights, "decode-limit", "too many point lights");
  for (const PointLight& light : s.lights)
    expect(point_light_problem(light).empty(), "decode-light", "a point light is out of range");
  expect(s.area_lights.size() <= limits.max_area_lights, "decode-limit", "too many area lights");
  for (const AreaLight& light : s.area_lights) {
    expect(area_light_power_problem(light.power).empty(), "decode-light",
           "an area light power is out of range");
    for (uint32_t face : light.faces)
      expect(face < s.faces.size(), "decode-index", "an area light names a face out of range");
  }
}

void check_textures(const Scene& s, const DecodeLimits& limits) {
  expect(s.textures.size() <= limits.max_textures, "decode-limit", "too many textures");
  uint64_t total = 0;
  for (const Texture& t : s.textures) {
    const uint64_t texels = uint64_t{t.width} * t.height;
    expect(t.width >= 1 && t.height >= 1 && t.width <= limits.max_texture_side &&
               t.height <= limits.max_texture_side && texels <= limits.max_texture_texels,
           "decode-limit", "a texture size is out of range");
    expect(t.is_8bit() ? t.srgb8.size() == texels * 3 && t.rgb.empty() : t.rgb.size() == texels * 3,
           "decode-count", "a texture does not hold W*H*3 values in one form");
    expect(
        std::all_of(t.rgb.begin(), t.rgb.end(), [](float v) { return std::isfinite(v) && v >= 0; }),
        "decode-nonfinite", "a texel is not finite and >= 0");
    total += texels;
  }
  expect(total <= limits.max_total_texels, "decode-limit", "more texels than the limit");
}

void check_decoded_scene(const Scene& s, const DecodeLimits& limits) {
  check_vertex_arrays(s, limits);
  check_face_arrays(s, limits);
  check_materials_and_lights(s, limits);
  check_textures(s, limits);
  expect(s.objects.empty() && s.cameras.empty() && s.active_camera == -1, "decode-server-only",
         "a decoded scene carries server-only fields");
}

// The path tracer builds its area light table on every block: it may not
// fail on an accepted scene.
void check_area_lights(const Scene& s) {
  try {
    const AreaLights lights(s);
  } catch (const std::exception& e) {
    finding("decode-area-light-unrenderable",
            std::string("accepted scene makes AreaLights throw: ") + e.what());
  }
}

// The client builds its Embree scene from what it decoded, and the path
// tracer its area light table on every block: neither may fail on an
// accepted scene (Embree's own assertions abort the process).
void check_renderable(const Scene& s) {
  static const EmbreeDevice device;
  try {
    const TraceScene trace(device, s);
  } catch (const std::exception& e) {
    finding("decode-embree-refuses",
            std::string("accepted scene makes TraceScene throw: ") + e.what());
  }
  check_area_lights(s);
}

// What was decoded encodes to messages that decode to the same messages.
void check_round_trip(const Scene& s, const DecodeLimits& limits) {
  const EncodedScene encoded = encode_scene(s);
  try {
    SceneDecoder again(limits);
    for (const Message& m : encoded.messages) again.accept(m);
    const DecodedScene decoded = again.finish();
    expect(decoded.id == encoded.id, "decode-round-trip",
           "the decoded id differs from the encoded");
    const EncodedScene re_encoded = encode_scene(decoded.scene);
    expect(re_encoded.messages == encoded.messages && re_encoded.id == encoded.id,
           "decode-round-trip", "decode(encode(scene)) differs from scene");
  } catch (const InputError& e) {
    finding("decode-round-trip", std::string("re-encoded scene refused: ") + e.what());
  }
}

// finish() leaves the decoder empty: a second finish lacks every array.
void check_decoder_reset(SceneDecoder& decoder) {
  try {
    decoder.finish();
    finding("decode-not-reset", "a second finish() succeeded on an empty decoder");
  } catch (const ProtocolError& e) {
    expect(e.reply() == Code::kBadSequence, "decode-not-reset",
           "an empty decoder's finish() is not 503");
  }
}

void finish_and_check(SceneDecoder& decoder, const DecodeLimits& limits) {
  std::optional<Scene> scene;
  try {
    scene = decoder.finish().scene;
  } catch (const ProtocolError& e) {
    expect(e.reply() == Code::kBadPayload || e.reply() == Code::kBadSequence, "decode-finish-code",
           "finish() failed with a code other than 502 or 503");
    check_error_reply(e);
    decoder = SceneDecoder(limits);
    return;
  }
  check_decoded_scene(*scene, limits);
  check_renderable(*scene);
  check_round_trip(*scene, limits);
  check_decoder_reset(decoder);
}

// ---- RENDER, BLOCK ----

void check_camera_rays(const RenderParams& p) {
  ScopedFlushDenormals flush_denormals;  // as render_samples runs
  const CameraRays rays(p.camera, p.width, p.height);
  const float w = static_cast<float>(p.width), h = static_cast<float>(p.height);
  for (const glm::vec2 point : {glm::vec2(0, 0), glm::vec2(w, 0), glm::vec2(0, h), glm::vec2(w, h),
                                glm::vec2(w / 2, h / 2)}) {
    const glm::vec3 d = rays.direction(point.x, point.y);
    const bool usable = finite(d) && d != glm::vec3(0.0f) && finite(glm::normalize(d));
    if (!usable)
      finding("render-camera-nan", "accepted RENDER camera gives ray direction " +
                                       std::to_string(d.x) + " " + std::to_string(d.y) + " " +
                                       std::to_string(d.z));
  }
}

void check_render_job(const protocol::RenderJob& job) {
  const RenderParams& p = job.params;
  for (uint32_t side : {p.width, p.height, p.block_width, p.block_height})
    expect(side >= 1 && side <= kMaxImageSide, "render-range", "bad image size");
  expect(p.spp >= 1, "render-range", "spp 0 accepted");
  expect(p.confidence > 0 && p.confidence < 1 && std::isfinite(p.time_limit) && p.time_limit >= 0,
         "render-range", "ci or time-limit out of range");
  expect(std::isfinite(p.range) && p.range > 0 && std::isfinite(p.stop_range) && p.stop_range > 0,
         "render-range", "range or stop-range out of range");
  expect(finite(p.camera.position) && finite(p.camera.target) && finite(p.camera.up) &&
             p.camera.vertical_fov_degrees > 0 && p.camera.vertical_fov_degrees < 180,
         "render-range", "camera out of range");
  check_camera_rays(p);
  const Message again = protocol::make_render(job);
  try {
    expect(protocol::make_render(protocol::parse_render(again)) == again, "render-round-trip",
           "make_render(parse_render(m)) differs from m");
  } catch (const InputError& e) {
    finding("render-round-trip", std::string("a re-made RENDER is refused: ") + e.what());
  }
}

void check_block(const Message& m, const protocol::BlockResult& r, const BlockGrid& grid) {
  expect(r.block < grid.block_count(), "block-range", "block index out of range");
  const uint64_t pixels = grid.block(r.block).pixel_count();
  expect(r.rgb.size() == 3 * pixels && r.samples.size() == pixels && r.variance.size() == pixels,
         "block-size", "block sizes differ from the grid's block");
  expect(
      std::all_of(r.rgb.begin(), r.rgb.end(), [](float v) { return std::isfinite(v) && v >= 0; }),
      "block-radiance", "radiance not finite and >= 0 accepted");
  for (size_t i = 0; i < r.variance.size(); ++i) {
    expect(std::isfinite(r.variance[i]) && r.variance[i] >= 0 &&
               (r.variance[i] == 0 || r.samples[i] >= 2),
           "block-variance",
           "a variance not finite and >= 0, or one of under two samples, accepted");
  }
  expect(protocol::make_block(r).payload == m.payload, "block-round-trip",
         "make_block(parse_block(m)) payload differs");
}

// ---- Protocol stream ----

// A frame the client renders for a RENDER, when it is small enough for a
// fuzz run (pixels times samples, and paths no deeper than this; RENDER's
// depth and bounces have no bound of their own).
constexpr uint64_t kMaxFuzzFrameSamples = 4096;
constexpr uint32_t kMaxFuzzPathLength = 16;
// Embree aborts on a ray whose origin lies beyond its range (kMaxCoordinate,
// core/scene/scene.h): the camera is a ray origin, and so is any point of the
// scene a path bounces from. The decoder and parse_render refuse such input.
bool scene_within_ray_range(const Scene& s) {
  return std::all_of(s.vertices.begin(), s.vertices.end(), within_coordinate_range) &&
         std::all_of(s.lights.begin(), s.lights.end(), [](const PointLight& light) {
           return within_coordinate_range(light.position);
         });
}
// Packets a time-limited frame may take before its (injected) clock runs out.
constexpr int kFuzzPacketsBeforeTimeout = 64;

// What a client or server would do with each message: the typed parse, and
// for the client's part (scene messages, INIT, RENDER) the client's own
// session code (client/session), rendering the frames that are small. An
// input error ends the session (a new one starts, as after a reconnect);
// only documented errors are caught.
class SessionModel {
 public:
  // The end of the stream: what the last frame's run sent.
  void end() { finish_run(); }

  void handle(const Message& m) {
    try {
      dispatch(m);
    } catch (const ProtocolError& e) {
      check_error_reply(e);
      reset();
    } catch (const PeerError& e) {
      expect(protocol::is_error(m.code) && e.code() == m.code, "peer-error-code",
             "PeerError for a message that is no 5xx");
      reset();
    }
  }

 private:
  static const EmbreeDevice& device() {
    static const EmbreeDevice device;
    return device;
  }

  void reset() {
    run_.reset();  // it renders from the session's scene
    session_.emplace(device());
  }

  void dispatch(const Message& m) {
    if (is_scene_message(m.code)) return on_scene_message(m);
    if (protocol::is_error(m.code)) return check_peer_error(m);
    switch (m.code) {
      case Code::kOk:
        return protocol::expect_ok(m);
      case Code::kHello:
        return check_hello(m);
      case Code::kScene:
        return on_scene(m);
      case Code::kHave:
        return (void)protocol::parse_have(m);
      case Code::kInit:
        return on_init(m);
      case Code::kRender:
        return on_render(m);
      case Code::kAssign:
      case Code::kCancel:
      case Code::kMinima:
        return on_frame_message(m);
      case Code::kBlock:
        return check_block(m, protocol::parse_block(m, grid_), grid_);
      case Code::kDone:
        return (void)protocol::parse_done(m);
      case Code::kPilot:
        return (void)protocol::parse_pilot(m, grid_);
      case Code::kAlive:
        return (void)protocol::frame_number(m);
      case Code::kQuit:
        return (void)protocol::free_text(m);
      default:
        finding("parser-unknown-code", "the parser returned a code no message has");
    }
  }

  static void check_peer_error(const Message& m) {
    try {
      protocol::expect_ok(m);
      finding("peer-error-accepted", "expect_ok accepted a 5xx");
    } catch (const PeerError& e) {
      expect(e.code() == m.code, "peer-error-code", "PeerError names another code");
    }
  }

  static void check_hello(const Message& m) {
    const protocol::Hello hello = protocol::parse_hello(m);
    expect(hello.token == (m.args.size() == 2 ? m.args[1] : std::string()), "hello-token",
           "HELLO token differs from the line's");
  }

  // A SCENE is answered OK (the session holds no scene of that id yet) or
  // HAVE with the same id (it does: the one it built last).
  void on_scene(const Message& m) {
    const std::string id = protocol::parse_scene(m);
    const std::optional<Message> reply = session_->handle(m);
    expect(reply && (reply->code == Code::kOk ||
                     (reply->code == Code::kHave && protocol::parse_have(*reply) == id)),
           "session-scene-reply", "SCENE is answered neither OK nor HAVE of its id");
  }

  void on_scene_message(const Message& m) {
    const std::optional<Message> reply = session_->handle(m);
    expect(reply && reply->code == Code::kOk, "session-scene-reply",
           "an accepted scene message is not answered OK");
  }

  // The client checks the scene and builds its Embree scene: a refusal is
  // 502 or 503, and nothing else may fail on a scene it accepted (Embree's
  // own assertions abort the process).
  void on_init(const Message& m) {
    const protocol::InitInfo info = protocol::parse_init(m);
    for (uint32_t side : {info.width, info.height, info.block_width, info.block_height})
      expect(side >= 1 && side <= kMaxImageSide, "init-range", "bad INIT size");
    grid_ = info.grid();
    finish_run();  // it renders from the scene INIT replaces (as the socket client drops it)
    try {
      const std::optional<Message> reply = session_->handle(m);
      expect(reply && reply->code == Code::kOk, "session-init-reply", "INIT is not answered OK");
    } catch (const ProtocolError& e) {
      expect(e.reply() == Code::kBadPayload || e.reply() == Code::kBadSequence,
             "decode-finish-code", "finish() failed with a code other than 502 or 503");
      throw;
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {
      finding("decode-embree-refuses",
              std::string("accepted scene makes TraceScene throw: ") + e.what());
      return;
    }
    const Scene& scene = session_->scene();
    check_decoded_scene(scene, DecodeLimits{});
    check_area_lights(scene);
    check_round_trip(scene, DecodeLimits{});
    expect(session_->init() == info, "session-init", "the session keeps other INIT sizes");
    scene_in_range_ = scene_within_ray_range(scene);
  }

  void on_render(const Message& m) {
    const protocol::RenderJob job = protocol::parse_render(m);
    check_render_job(job);
    grid_ = block_grid(job.params);
    finish_run();
    job_ = job;
    if (!session_->has_scene()) {
      session_->start(job, {});  // the client refuses it (503)
      finding("session-render-before-init", "a RENDER before INIT was accepted");
    }
    if (!within_coordinate_range(job.params.camera.position) || !scene_in_range_) {
      // The client would abort in Embree on this frame.
      finding("render-beyond-embree-range",
              "an accepted RENDER's camera or scene lies beyond Embree's ray range");
      return;
    }
    const uint64_t samples = uint64_t{job.params.width} * job.params.height * job.params.spp;
    if (samples <= kMaxFuzzFrameSamples && job.params.depth <= kMaxFuzzPathLength &&
        job.params.bounces <= kMaxFuzzPathLength)
      start_run(job);
  }

  // ASSIGN, CANCEL, MINIMA: checked against the frame's grid; the frame's
  // run (if it is small enough to render here) takes them and renders what
  // it holds, the server's MINIMA played from its PILOTs.
  void on_frame_message(const Message& m) {
    if (m.code == Code::kMinima) {
      check_minima(protocol::parse_minima(m, grid_, job_.params.spp));
    } else {
      check_block_list(m, m.code == Code::kAssign ? protocol::parse_assign(m, grid_)
                                                  : protocol::parse_cancel(m, grid_));
    }
    if (!run_) return;  // no frame, or one too large to render here
    if (!run_->wants(m)) {
      (void)session_->handle(m);  // of an older frame: ignored, else 503
      return;
    }
    if (m.code == Code::kAssign) {
      for (uint32_t b : protocol::parse_assign(m, grid_).blocks) ++assigned_[b];
      ++assigns_;
    }
    run_->take(m);
    try {
      run_->run_to_end([&] { return block_minima(metrics_, job_.params.spp); });
    } catch (const InputError& e) {
      finding("session-frame-refused", std::string("a valid frame throws: ") + e.what());
    }
  }

  void check_block_list(const Message& m, const protocol::BlockList& list) {
    expect(!list.blocks.empty() && std::is_sorted(list.blocks.begin(), list.blocks.end()) &&
               std::adjacent_find(list.blocks.begin(), list.blocks.end()) == list.blocks.end() &&
               list.blocks.back() < grid_.block_count(),
           "block-list-range", "an accepted ASSIGN or CANCEL is empty, unordered or out of range");
    const Message again =
        m.code == Code::kAssign ? protocol::make_assign(list) : protocol::make_cancel(list);
    expect(again == m, "block-list-round-trip", "make(parse(m)) differs from m");
  }

  void check_minima(const protocol::Minima& minima) {
    expect(minima.per_block.size() == grid_.block_count(), "minima-size",
           "MINIMA's count differs from the grid's blocks");
  }

  // The frame's blocks as the client renders them: every block sent as often
  // as it was assigned (once, unless cancelled first), well-formed, and one
  // DONE for every ASSIGN.
  void start_run(const protocol::RenderJob& job) {
    const BlockGrid grid = block_grid(job.params);
    sent_.assign(grid.block_count(), 0);
    assigned_.assign(grid.block_count(), 0);
    metrics_.assign(grid.block_count(), 0.0);
    dones_ = assigns_ = 0;
    packets_ = 0;
    const FrameSink sink = message_sink([this, grid](const Message& out) {
      switch (out.code) {
        case Code::kBlock: {
          const protocol::BlockResult r = protocol::parse_block(out, grid);
          check_block(out, r, grid);
          expect(r.frame == job_.frame && assigned_[r.block] > 0, "session-block-owner",
                 "the session sent a block of another frame, or one it was not given");
          ++sent_[r.block];
          break;
        }
        case Code::kPilot: {
          const protocol::PilotResult pilot = protocol::parse_pilot(out, grid);
          expect(needs_block_minima(job_.params.pilot), "session-pilot",
                 "a PILOT for a method that needs no minima");
          metrics_[pilot.block] = pilot.metric;
          break;
        }
        case Code::kDone:
          expect(protocol::parse_done(out) == job_.frame, "session-done", "DONE of another frame");
          ++dones_;
          break;
        default:
          finding("session-sent", "the session sent a message that is no frame result");
      }
    });
    FrameHooks hooks;
    hooks.between_packets = [this] { ++packets_; };
    hooks.seconds_left = [this] { return packets_ > kFuzzPacketsBeforeTimeout ? 0.0 : 1.0; };
    run_.emplace(session_->start(job, sink, hooks));
  }

  // A frame ends (a newer RENDER, the end of the stream): what its run sent.
  void finish_run() {
    if (!run_) return;
    const bool idle = run_->status() == FrameRun::Status::kIdle;
    run_.reset();
    if (!idle) return;  // a cancelled block may still be held: nothing to count
    for (size_t b = 0; b < sent_.size(); ++b) {
      expect(sent_[b] <= assigned_[b], "session-blocks",
             "a block is sent more often than assigned");
    }
    expect(dones_ == assigns_, "session-done", "the ASSIGNs are not answered by one DONE each");
  }

  std::optional<ClientSession> session_{std::in_place, device()};
  BlockGrid grid_{1, 1, 1, 1};
  bool scene_in_range_ = true;
  // The last RENDER's frame, while it is small enough to render here.
  std::optional<FrameRun> run_;
  protocol::RenderJob job_;
  std::vector<int> sent_, assigned_;
  std::vector<double> metrics_;
  uint32_t dones_ = 0, assigns_ = 0;
  int packets_ = 0;
};

protocol::Limits stream_limits(uint8_t flags) {
  switch (flags & 3) {
    case 0:
      return {};
    case 1:
      return {256, 4096};
    case 2:
      return {16, 16};
    default:
      return {2, 0};  // "OK" only
  }
}

// Read sizes as a socket might deliver them, from a seed in the flags byte.
class ChunkSizes {
 public:
  explicit ChunkSizes(uint8_t flags)
      : state_(2654435761u * (flags >> 2) + 1), max_(kMax[(flags >> 2) & 3]) {}
  size_t next() {
    state_ ^= state_ << 13;
    state_ ^= state_ >> 17;
    state_ ^= state_ << 5;
    return 1 + state_ % max_;
  }

 private:
  static constexpr uint32_t kMax[4] = {1, 3, 64, 4096};
  uint32_t state_;
  uint32_t max_;
};

struct ParseRun {
  std::vector<Message> messages;
  std::optional<Code> error;
};

// After the first error every next() throws it again and input is ignored.
void check_sticky(MessageParser& parser, Code reply) {
  parser.feed("OK\n");
  try {
    parser.next();
    finding("parser-not-sticky", "next() returned after the parser failed");
  } catch (const ProtocolError& e) {
    expect(e.reply() == reply, "parser-not-sticky", "the repeated error has another code");
  }
}

// Takes every complete message; false once the parser's error is reached.
bool drain(MessageParser& parser, ParseRun& run) {
  try {
    while (std::optional<Message> m = parser.next()) run.messages.push_back(std::move(*m));
    return true;
  } catch (const ProtocolError& e) {
    run.error = e.reply();
    check_error_reply(e);
    check_sticky(parser, e.reply());
    return false;
  }
}

// The bytes held are the stream's tail since the last message: a partial
// line is refused once it is known to be too long, a payload never exceeds
// its limit.
void check_buffered(const MessageParser& parser, std::string_view fed,
                    const protocol::Limits& limits) {
  const size_t held = parser.buffered();
  expect(held <= fed.size(), "parser-buffer", "holds more bytes than were fed");
  const std::string_view tail = fed.substr(fed.size() - std::min(held, fed.size()));
  const size_t newline = tail.find('\n');
  if (newline == std::string_view::npos) {
    expect(held <= limits.max_line + 1, "parser-buffer", "buffers a partial line beyond the limit");
    expect(held <= limits.max_line || tail.back() == '\r', "parser-buffer",
           "buffers a line that is already too long");
  } else {
    expect(newline + 1 <= limits.max_line + 2, "parser-buffer", "holds a header beyond the limit");
    expect(held - (newline + 1) < limits.max_payload, "parser-buffer",
           "holds a whole payload or more than the limit");
  }
}

ParseRun parse_whole(std::string_view stream, const protocol::Limits& limits) {
  MessageParser parser(limits);
  ParseRun run;
  parser.feed(stream);
  drain(parser, run);
  return run;
}

ParseRun parse_in_chunks(std::string_view stream, const protocol::Limits& limits,
                         ChunkSizes chunks) {
  MessageParser parser(limits);
  ParseRun run;
  size_t fed = 0;
  while (fed < stream.size()) {
    const size_t n = std::min(chunks.next(), stream.size() - fed);
    parser.feed(stream.substr(fed, n));
    fed += n;
    if (!drain(parser, run)) break;
    check_buffered(parser, stream.substr(0, fed), limits);
  }
  return run;
}

// A parsed message formats (format() throws on what the grammar forbids) and
// reads back as itself.
void check_reformat(const Message& m, const protocol::Limits& limits) {
  const std::string wire = protocol::format(m);
  MessageParser parser(limits);
  parser.feed(wire);
  try {
    const std::optional<Message> back = parser.next();
    expect(back && *back == m && parser.buffered() == 0, "parser-reformat",
           "parse(format(m)) differs from m");
  } catch (const ProtocolError& e) {
    finding("parser-reformat", std::string("format(m) of a parsed m is refused: ") + e.what());
  }
}

// ---- Config ----

const char* const kConfigFile = "fuzz.cfg";

// Every name the shared configs MODIFY, so that their objects apply.
Scene config_base_scene() {
  Scene s;
  for (const char* name :
       {"white", "red", "green", "grey", "floor", "light", "lightmat", "capmat", "checkred",
        "checkyel", "mirror", "glass", "phong10", "phong100", "phong1000", "white"}) {
    Material m = test::diffuse_material({0.5f, 0.5f, 0.5f});
    m.name = name;
    s.materials.push_back(m);
  }
  uint32_t face = 0;
  for (const char* name : {"light", "lightcap", "box", "light"}) {
    const glm::vec3 offset(static_cast<float>(face), 0, 0);
    test::add_triangle(s, offset, offset + glm::vec3(1, 0, 0), offset + glm::vec3(0, 1, 0), 0);
    s.objects.push_back(Object{name, face++, 1});
  }
  s.lights = {PointLight{"lamp1", {0, 0, 3}, {5, 5, 5}}, PointLight{"lamp2", {1, 0, 3}, {1, 1, 1}}};
  s.cameras = {Camera{"cam3ds", {0, -5, 1}, {0, 0, 0}, {0, 0, 1}, 45, FovAxis::kHorizontal}};
  s.active_camera = 0;
  return s;
}

// "fuzz.cfg:<line>: <problem>", the line within the text (or one past it).
void check_config_error(const std::string& what, std::string_view text) {
  const std::string prefix = std::string(kConfigFile) + ":";
  expect(what.starts_with(prefix), "config-error-place", "error does not start with the file");
  const size_t digits_end = what.find_first_not_of("0123456789", prefix.size());
  expect(digits_end != std::string::npos && digits_end > prefix.size() &&
             what.compare(digits_end, 2, ": ") == 0 && what.size() > digits_end + 2,
         "config-error-place", "error has no '<line>: <problem>'");
  const size_t lines = static_cast<size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
  const size_t line = std::strtoull(what.c_str() + prefix.size(), nullptr, 10);
  expect(line >= 1 && line <= lines, "config-error-place", "error names a line not in the text");
}

// Whatever a config creates or changes passes the loader's final checks.
void check_configured_scene(const Scene& scene, const Scene& base) {
  expect(scene.materials.size() >= base.materials.size() &&
             scene.lights.size() >= base.lights.size() &&
             scene.cameras.size() >= base.cameras.size(),
         "config-counts", "the config removed materials, lights or cameras");
  Scene finished = scene;
  LoadReport report;
  try {
    finalize_scene(finished, report);
  } catch (const InputError& e) {
    finding("config-accepted-invalid", std::string("finalize_scene refuses it: ") + e.what());
  }
}

bool same_material(const Material& a, const Material& b) {
  return a.name == b.name && a.diffuse == b.diffuse && a.specular == b.specular &&
         a.exponent == b.exponent && a.reflection == b.reflection && a.refraction == b.refraction &&
         a.ior == b.ior;
}

bool same_camera(const Camera& a, const Camera& b) {
  return a.name == b.name && a.position == b.position && a.target == b.target && a.up == b.up &&
         a.fov_degrees == b.fov_degrees && a.fov_axis == b.fov_axis;
}

bool same_config_fields(const Scene& a, const Scene& b) {
  auto same_light = [](const PointLight& x, const PointLight& y) {
    return x.name == y.name && x.position == y.position && x.intensity == y.intensity;
  };
  auto same_area = [](const AreaLight& x, const AreaLight& y) {
    return x.name == y.name && x.power == y.power;
  };
  return std::ranges::equal(a.materials, b.materials, same_material) &&
         std::ranges::equal(a.cameras, b.cameras, same_camera) &&
         std::ranges::equal(a.lights, b.lights, same_light) &&
         std::ranges::equal(a.area_lights, b.area_lights, same_area) &&
         a.active_camera == b.active_camera;
}

// The result of applying `text`: the scene, or the error text.
struct ConfigOutcome {
  Scene scene;
  std::optional<std::string> error;
};

ConfigOutcome apply_to(const Scene& base, std::string_view text) {
  ConfigOutcome outcome{base, std::nullopt};
  try {
    apply_config(outcome.scene, text, kConfigFile);
  } catch (const InputError& e) {
    outcome.error = e.what();
  }
  return outcome;
}

std::string with_crlf(std::string_view text) {
  std::string out;
  out.reserve(text.size() * 2);
  for (char c : text) {
    if (c == '\n') out += '\r';
    out += c;
  }
  return out;
}

// ---- Scene decoder input ----

constexpr Code kSceneCodes[] = {
    Code::kVertices,      Code::kVertexNormals, Code::kFaces,      Code::kFaceNormals,
    Code::kFaceMaterials, Code::kMaterials,     Code::kLights,     Code::kAreaLights,
    Code::kTexCoords,     Code::kTexture,       Code::kFaceSmooth,
};
constexpr uint8_t kOtherMessageTag = 12;
constexpr uint8_t kTagCount = 13;
constexpr Code kOtherCodes[] = {Code::kOk,     Code::kHello, Code::kInit,
                                Code::kRender, Code::kBlock, Code::kDone,
                                Code::kError,  Code::kLimit, Code::kQuit};

DecodeLimits decoder_limits(uint8_t flags) {
  if ((flags & 1) == 0) return {};
  // Small enough that inputs of a few hundred bytes reach every limit.
  return DecodeLimits{64, 64, 8, 8, 8, 4, 16, 64, 96, 64};
}

class ByteReader {
 public:
  ByteReader(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ == size_; }
  uint8_t u8() { return empty() ? 0 : data_[pos_++]; }
  uint16_t u16() {
    const uint8_t low = u8();
    return static_cast<uint16_t>(low | (u8() << 8));
  }
  std::string bytes(size_t n) {
    n = std::min(n, size_ - pos_);
    std::string out(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return out;
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

Message next_decoder_message(uint8_t tag, ByteReader& in) {
  if (tag == kOtherMessageTag) {
    const Code code = kOtherCodes[in.u8() % std::size(kOtherCodes)];
    Message m{code, {}, {}};
    if (protocol::is_error(code)) m.args.push_back("peer text");
    return m;
  }
  Message m{kSceneCodes[tag], {}, {}};
  const uint16_t length = in.u16();
  if (m.code == Code::kTexture) {
    for (int i = 0; i < 3; ++i) m.args.push_back(std::to_string(in.u16()));
    m.args.push_back(in.u8() == 0 ? "srgb8" : "f32");
  }
  m.args.push_back(in.u8() == 0 ? "raw" : "zstd");
  m.args.push_back(std::to_string(in.u16()));
  m.payload = in.bytes(length);
  return m;
}

void check_decode_error(const ProtocolError& e, const Message& m) {
  const bool known = e.reply() == Code::kBadPayload || e.reply() == Code::kBadSequence ||
                     e.reply() == Code::kLimit ||
                     (e.reply() == Code::kBadLine && m.code == Code::kTexture);
  expect(known, "decode-error-code", "accept() failed with an undocumented code");
  expect(is_scene_message(m.code) || e.reply() == Code::kBadSequence, "decode-error-code",
         "a non-scene message is not refused with 503");
  check_error_reply(e);
}

void put_u16(std::string& out, size_t v) {
  if (v > 0xffff) throw std::invalid_argument("scene_decoder_input: value beyond u16");
  out += static_cast<char>(v & 0xff);
  out += static_cast<char>(v >> 8);
}

// ---- Seeds ----

// The docs' example scene: one triangle, one material, one point light.
Scene seed_scene_small() {
  Scene s;
  test::add_triangle(s, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0);
  s.materials = {test::diffuse_material({0.8f, 0.8f, 0.8f})};
  s.lights = {PointLight{"lamp", {0, 0, 2}, {5, 5, 5}}};
  return s;
}

// Every optional array: smooth faces, texcoords, two textures, area lights.
Scene seed_scene_full() {
  Scene s = seed_scene_small();
  test::add_triangle(s, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, 1);
  s.vertex_normals.assign(s.vertices.size(), glm::vec3(0, 0, 1));
  s.texcoords.assign(s.vertices.size(), glm::vec2(0.25f, 0.75f));
  s.face_smooth = {0, 1};
  Material textured = test::diffuse_material({0.5f, 0.25f, 0.125f});
  textured.specular = {0.1f, 0.1f, 0.1f};
  textured.exponent = 20;
  textured.reflection = 0.25f;
  textured.refraction = 0.5f;
  textured.ior = 1.5f;
  textured.texture = 1;
  s.materials.push_back(textured);
  s.area_lights = {AreaLight{"panel", 100, {1}}, AreaLight{"both", 2.5f, {0, 1}}};
  s.textures = {Texture{"a.png", 2, 1, {}, {0.1f, 0.2f, 0.3f, 0.4f, 0.5f, 0.6f}},
                Texture{"b.png", 1, 2, {255, 255, 255, 0, 0, 0}, {}}};
  return s;
}

protocol::RenderJob seed_job(Algorithm algorithm) {
  protocol::RenderJob job;
  job.params.width = 5;
  job.params.height = 2;
  job.params.block_width = 2;
  job.params.block_height = 2;
  job.params.algorithm = algorithm;
  job.params.spp = 16;
  job.params.seed = 42;
  job.params.camera = CameraView{{0.5f, -3, 1}, {0.5f, 0.5f, 0}, {0, 0, 1}, 40};
  return job;
}

// A whole session, both directions in one stream (the parser does not care
// who sends what).
std::string session_stream(const Scene& scene, Algorithm algorithm) {
  std::vector<Message> session = {protocol::make_hello("s3cret"), protocol::make_ok()};
  EncodedScene encoded = encode_scene(scene);
  session.push_back(protocol::make_scene(encoded.id));
  session.push_back(protocol::make_ok());
  for (Message& m : encoded.messages) {
    session.push_back(std::move(m));
    session.push_back(protocol::make_ok());
  }
  const protocol::RenderJob job = seed_job(algorithm);
  session.push_back(protocol::make_init(job.params));
  session.push_back(protocol::make_render(job));
  const BlockGrid grid = block_grid(job.params);
  const std::vector<uint32_t> share = grid.interleaved_share(2, 0);
  session.push_back(protocol::make_assign({0, share}));
  session.push_back(protocol::make_cancel({0, {share.back()}}));
  for (uint32_t b : share) {
    const uint32_t pixels = grid.block(b).pixel_count();
    session.push_back(protocol::make_block({0, b, std::vector<float>(3 * pixels, 0.5f),
                                            std::vector<uint32_t>(pixels, 16),
                                            std::vector<float>(pixels, 0.01f)}));
  }
  session.push_back(protocol::make_done(0));
  session.push_back(protocol::make_quit("bye"));
  std::string stream;
  for (const Message& m : session) stream += protocol::format(m);
  return stream;
}

}  // namespace

void set_findings_throw(bool throw_findings) {
  g_throw_findings = throw_findings;
}

void ignore_finding(std::string_view id) {
  ignored_findings().emplace(id);
}

bool finding_ignored(std::string_view id) {
  return ignored_findings().count(id) != 0;
}

int fuzz_protocol_stream(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const uint8_t flags = data[0];
  const std::string_view stream(reinterpret_cast<const char*>(data + 1), size - 1);
  const protocol::Limits limits = stream_limits(flags);
  const ParseRun whole = parse_whole(stream, limits);
  const ParseRun chunked = parse_in_chunks(stream, limits, ChunkSizes(flags));
  expect(whole.messages == chunked.messages && whole.error == chunked.error, "parser-split",
         "the messages depend on how the stream was cut into reads");
  SessionModel session;
  for (const Message& m : whole.messages) {
    check_reformat(m, limits);
    session.handle(m);
  }
  session.end();
  return 0;
}

int fuzz_config(const uint8_t* data, size_t size) {
  static const Scene base = config_base_scene();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const ConfigOutcome outcome = apply_to(base, text);
  if (outcome.error) {
    check_config_error(*outcome.error, text);
  } else {
    check_configured_scene(outcome.scene, base);
  }
  // LF and CR LF line ends are the same config.
  const ConfigOutcome crlf = apply_to(base, with_crlf(text));
  expect(crlf.error == outcome.error && same_config_fields(crlf.scene, outcome.scene),
         "config-crlf", "CR LF line ends change the outcome");
  return 0;
}

int fuzz_scene_decoder(const uint8_t* data, size_t size) {
  ByteReader in(data, size);
  const DecodeLimits limits = decoder_limits(in.u8());
  SceneDecoder decoder(limits);
  bool pending = false;  // messages accepted since the last finish()
  while (!in.empty()) {
    const uint8_t tag = in.u8() % kTagCount;
    if (tag == kDecoderFinishTag) {
      finish_and_check(decoder, limits);
      pending = false;
      continue;
    }
    const Message m = next_decoder_message(tag, in);
    try {
      decoder.accept(m);
      pending = true;
    } catch (const ProtocolError& e) {
      check_decode_error(e, m);
      decoder = SceneDecoder(limits);  // the client closes; the next session starts afresh
      pending = false;
    } catch (const PeerError& e) {
      expect(protocol::is_error(m.code) && e.code() == m.code, "peer-error-code",
             "PeerError for a message that is no 5xx");
      decoder = SceneDecoder(limits);
      pending = false;
    }
  }
  if (pending) finish_and_check(decoder, limits);
  return 0;
}

std::string protocol_stream_input(uint8_t flags, std::string_view stream) {
  return std::string(1, static_cast<char>(flags)) + std::string(stream);
}

std::string scene_decoder_input(uint8_t flags, const std::vector<Message>& messages, bool finish) {
  std::string out(1, static_cast<char>(flags));
  for (const Message& m : messages) {
    const auto* code = std::find(std::begin(kSceneCodes), std::end(kSceneCodes), m.code);
    if (code == std::end(kSceneCodes))
      throw std::invalid_argument("scene_decoder_input: not a scene message");
    out += static_cast<char>(code - std::begin(kSceneCodes));
    put_u16(out, m.payload.size());
    const size_t own = m.args.size() - 2;  // then <packing> <raw>
    for (size_t i = 0; i < own; ++i) {
      if (i == 3) {
        out += static_cast<char>(m.args[i] == "srgb8" ? 0 : 1);
      } else {
        put_u16(out, std::stoul(m.args[i]));
      }
    }
    out += static_cast<char>(m.args[own] == "raw" ? 0 : 1);
    put_u16(out, std::stoul(m.args[own + 1]));
    out += m.payload;
  }
  if (finish) out += static_cast<char>(kDecoderFinishTag);
  return out;
}

std::vector<Seed> protocol_stream_seeds() {
  const std::string small = session_stream(seed_scene_small(), Algorithm::kRayTracing);
  const std::string full = session_stream(seed_scene_full(), Algorithm::kPathTracing);
  const std::string replies =
      "OK\nOK done\r\n500 ERROR boom\n501 BADLINE byte 0: bad\n502 BADPAYLOAD\n"
      "503 BADSEQUENCE x\n504 VERSION 2\n505 AUTH no\n506 LIMIT too long\n600 QUIT\n";
  const std::string crlf = "100 HELLO 3\r\nOK\r\n212 SCENE " + encode_scene(Scene{}).id +
                           "\r\nOK\r\n200 VERTICES raw 0 0\r\n202 FACES raw 0 0\r\n203 "
                           "FACENORMALS raw 0 0\r\n204 FACEMATERIALS raw 0 0\r\n205 MATERIALS "
                           "raw 0 0\r\n210 INIT 1 1 1 1\r\n";
  return {
      {"session_small", protocol_stream_input(0x00, small)},
      {"session_full", protocol_stream_input(0x00, full)},
      {"session_full_bytewise", protocol_stream_input(0x00 | (4 << 2), full)},
      {"session_small_limits", protocol_stream_input(0x01 | (6 << 2), full)},
      {"replies", protocol_stream_input(0x00 | (1 << 2), replies)},
      {"replies_tiny_limits", protocol_stream_input(0x03, "OK\nOK\r\nOKAY\n")},
      {"crlf_empty_scene", protocol_stream_input(0x02 | (3 << 2), crlf)},
  };
}

std::vector<Seed> scene_decoder_seeds() {
  const std::vector<Message> small = encode_scene(seed_scene_small()).messages;
  const std::vector<Message> full = encode_scene(seed_scene_full()).messages;
  const std::vector<Message> reversed(full.rbegin(), full.rend());
  return {
      {"small", scene_decoder_input(0, small, true)},
      {"full", scene_decoder_input(0, full, true)},
      {"full_small_limits", scene_decoder_input(1, full, true)},
      {"full_reversed", scene_decoder_input(0, reversed, true)},
      {"small_then_full",
       scene_decoder_input(0, small, true) + scene_decoder_input(0, full, true).substr(1)},
      {"empty_scene", scene_decoder_input(0, encode_scene(Scene{}).messages, true)},
  };
}

}  // namespace dtracer
