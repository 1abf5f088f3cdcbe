#include "server/display/panel.h"

#include <imgui.h>
#include <imgui_stdlib.h>

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <iterator>

#include "core/adaptive/adaptive.h"

namespace dtracer {
namespace {

void tip(const char* text) {
  if (ImGui::IsItemHovered(ImGuiHoveredFlags_AllowWhenDisabled)) ImGui::SetTooltip("%s", text);
}

bool input_u32(const char* label, uint32_t* value, const char* help) {
  const uint32_t one = 1, ten = 10;
  const bool changed = ImGui::InputScalar(label, ImGuiDataType_U32, value, &one, &ten);
  tip(help);
  return changed;
}

void pilot_combo(RenderParams& p) {
  // Labels in the order of kPilotMethodNames.
  static constexpr const char* kLabels[] = {
      "off (fixed spp)", "snr (pilot + Student-t)", "contrast (pilot + Student-t)",
      "halfbuffer (noise threshold)", "interval (pilot + Student-t, no minima)"};
  static_assert(std::size(kLabels) == kPilotMethodNames.size());
  int current = 0;
  for (size_t i = 0; i < kPilotMethodNames.size(); ++i) {
    if (kPilotMethodNames[i].second == p.pilot) current = int(i);
  }
  if (ImGui::Combo("pilot method", &current, kLabels, int(std::size(kLabels)))) {
    p.pilot = kPilotMethodNames[size_t(current)].second;
  }
  tip("Adaptive sampling. off: every pixel takes exactly 'samples / pixel'.\n"
      "interval (default): after a pilot pass, each pixel stops at the CI level below.\n"
      "snr, contrast: the pilot also ranks blocks by noise (sigma/mu) or contrast and sets\n"
      "each block's minimum (thesis eq. 4.4).\n"
      "halfbuffer: Cycles' half-buffer noise threshold. 'samples / pixel' is the maximum.");
}

void roulette_combo(RenderParams& p) {
  // Labels in the order of kRouletteNames.
  static constexpr const char* kLabels[] = {"throughput (default)", "thesis (absorption event)"};
  static_assert(std::size(kLabels) == kRouletteNames.size());
  int current = 0;
  for (size_t i = 0; i < kRouletteNames.size(); ++i) {
    if (kRouletteNames[i].second == p.roulette) current = int(i);
  }
  if (ImGui::Combo("roulette", &current, kLabels, int(std::size(kLabels)))) {
    p.roulette = kRouletteNames[size_t(current)].second;
  }
  tip("How a path ends. throughput: every hit keeps the path and multiplies it by the\n"
      "albedo; after a few events it survives with its throughput (less noise per sample).\n"
      "thesis: absorption is one of the events at every hit (the thesis' estimator).");
}

void render_section(DisplaySettings& s) {
  if (!ImGui::CollapsingHeader("Render", ImGuiTreeNodeFlags_DefaultOpen)) return;
  RenderParams& p = s.render;
  int algorithm = p.algorithm == Algorithm::kPathTracing ? 1 : 0;
  if (ImGui::Combo("algorithm", &algorithm, "ray tracing (Whitted)\0path tracing\0")) {
    p.algorithm = algorithm == 1 ? Algorithm::kPathTracing : Algorithm::kRayTracing;
  }
  tip("Whitted ray tracing: point lights, mirror and glass rays.\n"
      "Path tracing: global illumination with area and point lights. Keys 1 / 2.");
  ImGui::BeginDisabled(p.algorithm != Algorithm::kRayTracing);
  input_u32("branching depth", &p.depth,
            "Whitted depth D: hits at depth < D spawn mirror and refraction rays\n"
            "(0 = direct light only).");
  ImGui::EndDisabled();
  ImGui::BeginDisabled(p.algorithm != Algorithm::kPathTracing);
  input_u32("bounces", &p.bounces,
            "Path tracing scattering events B: 0 = emitters only, 1 = direct light, 5 = thesis "
            "default.");
  roulette_combo(p);
  ImGui::EndDisabled();
  input_u32("samples / pixel", &p.spp,
            "Camera samples per pixel (box filter); the maximum with an adaptive pilot\n"
            "method. Keys [ and ] halve and double it.");
  pilot_combo(p);
  ImGui::BeginDisabled(!uses_confidence_interval(p.pilot));
  ImGui::InputDouble("CI level", &p.confidence, 0.0001, 0.001, "%.4f");
  tip("Confidence level of the Student-t stopping rule of interval, snr and contrast\n"
      "(0.5 .. 0.999999): a pixel of n samples stops once its interval is below sqrt(n / spp)\n"
      "levels at the stop range.");
  ImGui::EndDisabled();
  ImGui::BeginDisabled(p.pilot == PilotMethod::kOff);
  ImGui::SliderFloat("stop range", &p.stop_range, 1.0f, 65536.0f, "%.0f",
                     ImGuiSliderFlags_Logarithmic);
  tip("The range the adaptive stop judges at: its statistics see clamp(radiance / stop range),\n"
      "and interval, snr and contrast stop a pixel of n samples once its interval spans less than\n"
      "sqrt(n / spp) 8-bit sRGB levels of that. Larger stops sooner (noisier, faster); it\n"
      "sees radiance up to the stop range, where the highlights' error is. The display range\n"
      "does not change it.");
  ImGui::EndDisabled();
  ImGui::InputDouble("time limit (s)", &p.time_limit, 1.0, 10.0, "%.1f");
  tip("Seconds per frame the clients may spend; 0 = no limit. Samples / pixel still caps\n"
      "each pixel, so raise it for the time to be spent (the command line's --time-limit\n"
      "without --spp lets a pixel take up to 2^20).");
  ImGui::BeginDisabled(p.pilot == PilotMethod::kOff);
  ImGui::InputDouble("target error", &p.target_error, 0.001, 0.01, "%.4f");
  tip("The estimated RMSE (linear radiance) a frame stops at; 0 = none. Each pixel stops\n"
      "once its estimated error meets its share of it, in place of the method's own test,\n"
      "at most samples / pixel; with a time limit, whichever comes first.");
  ImGui::EndDisabled();
  uint32_t block[2] = {p.block_width, p.block_height};
  if (ImGui::InputScalarN("block W H", ImGuiDataType_U32, block, 2)) {
    p.block_width = block[0];
    p.block_height = block[1];
  }
  tip("Image block size in pixels: the unit of work a client renders and sends back.\n"
      "Smaller blocks show progress sooner; larger ones cost less per block.");
  ImGui::InputScalar("seed", ImGuiDataType_U64, &p.seed);
  tip("Frame seed: the same seed gives the same image, whatever the client count.");
  ImGui::Checkbox("preview while moving", &s.preview_while_moving);
  tip("While the camera moves, render 1 sample per pixel with depth and bounces capped\n"
      "at 2, and refine with the settings above once it stops.");
  int scale = static_cast<int>(s.preview_scale);
  if (ImGui::SliderInt("preview scale", &scale, 1, 4))
    s.preview_scale = static_cast<uint32_t>(scale);
  tip("Previews render 1/scale of the width and height, each pixel shown as scale x scale:\n"
      "at 2 a quarter of the rays, so the image keeps up with a moving camera.");
  input_u32("refine to spp", &s.refine_spp,
            "While the camera is still, render the frame again at 2, 4, 8, ... times\n"
            "'samples / pixel', up to this many (0: no passes). A pass of N is the headless\n"
            "render of N. None under a time limit, and none once the target error is met.");
}

void display_section(DisplaySettings& s) {
  if (!ImGui::CollapsingHeader("Display", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::SliderFloat("range", &s.render.range, 0.01f, 100.0f, "%.3f", ImGuiSliderFlags_Logarithmic);
  tip("Shown value = clamp(radiance / range) with the sRGB curve (as PNG/BMP exports).\n"
      "Applied on the GPU: instant, no re-render (the adaptive stop has its own\n"
      "'stop range'). Keys + and -.");
  int zoom = s.zoom == Zoom::kActual ? 1 : 0;
  ImGui::RadioButton("fit window", &zoom, 0);
  tip("Scale the image to the window, keeping its aspect (letterbox). Key Z.");
  ImGui::SameLine();
  ImGui::RadioButton("1:1 pixels", &zoom, 1);
  tip("One image pixel per screen pixel, centred. Key Z.");
  s.zoom = zoom == 1 ? Zoom::kActual : Zoom::kFit;
}

void camera_section(PanelModel& m, UiActions& actions) {
  if (!ImGui::CollapsingHeader("Camera", ImGuiTreeNodeFlags_DefaultOpen)) return;
  CameraView c = m.camera.camera();
  bool edited = ImGui::InputFloat3("position", &c.position.x, "%.3f");
  tip("Eye position, scene space (+Z up). WASD / QE or the arrow keys move it.");
  edited |= ImGui::InputFloat3("target", &c.target.x, "%.3f");
  tip("Look-at point. Right drag orbits around it; the wheel dollies towards it.");
  edited |= ImGui::SliderFloat("fov", &c.vertical_fov_degrees, 5.0f, 120.0f, "%.1f deg");
  tip("Vertical field of view, full angle.");
  if (edited && c.position != c.target) {
    m.camera.set(c);
    m.camera.set_fov(c.vertical_fov_degrees);
    actions.camera_moved_by_user = true;
  }
  ImGui::SliderFloat("speed", &m.settings.speed, 0.05f, 20.0f, "%.2fx",
                     ImGuiSliderFlags_Logarithmic);
  tip("Camera speed multiplier. 1x moves a quarter of the scene's size per second\n"
      "(Shift: 4x, Alt: 1/4x).");
  actions.reset_camera |= ImGui::Button("reset camera (R)");
  tip("Back to the scene's camera.");
  ImGui::SameLine();
  ImGui::TextDisabled("scene size %.3g", m.camera.scene_size());
  tip("Diagonal of the scene's bounding box: the unit of camera speed.");
}

int format_index(ImageFormat format) {
  return format == ImageFormat::kBmp ? 0 : format == ImageFormat::kPng ? 1 : 2;
}

void export_section(PanelModel& m, UiActions& actions) {
  if (!ImGui::CollapsingHeader("Export", ImGuiTreeNodeFlags_DefaultOpen)) return;
  ImGui::InputText("file", &m.exports.name);
  tip("File name for 'save frame'; the extension follows the format.");
  int format = format_index(m.exports.format);
  if (ImGui::Combo("format", &format, "BMP\0PNG\0EXR\0")) {
    m.exports.format = format == 0   ? ImageFormat::kBmp
                       : format == 1 ? ImageFormat::kPng
                                     : ImageFormat::kExr;
  }
  tip("PNG and BMP: 8-bit sRGB of clamp(L / range), as shown.\n"
      "EXR: linear radiance plus a per-pixel 'spp' channel.");
  actions.save_frame |= ImGui::Button("save frame (Ctrl+S)");
  tip("Writes the frame as shown now (partial if it is still rendering).");
  ImGui::SameLine();
  actions.screenshot |= ImGui::Button("screenshot (F12)");
  tip("Saves the whole window, panel included, as <file>_window.png.");
  ImGui::TextDisabled("-> %s", export_path(m.exports).string().c_str());
}

void point_list(PanelModel& m, UiActions& actions) {
  const auto& points = m.animation.path.points;
  if (ImGui::BeginListBox("##points",
                          ImVec2(-FLT_MIN, 5.5f * ImGui::GetTextLineHeightWithSpacing()))) {
    for (size_t i = 0; i < points.size(); ++i) {
      const ControlPoint& p = points[i];
      char label[160];
      std::snprintf(label, sizeof label, "t=%.2f  (%.2f %.2f %.2f)  fov %.1f##%zu", p.time,
                    p.position.x, p.position.y, p.position.z, p.fov_degrees, i);
      if (ImGui::Selectable(label, m.edit.selected == int(i),
                            ImGuiSelectableFlags_AllowDoubleClick)) {
        m.edit.selected = int(i);
        if (ImGui::IsMouseDoubleClicked(0)) actions.go_to_point = true;
      }
    }
    ImGui::EndListBox();
  }
  tip("Control points, in time order. Click selects, double click moves the camera there.");
}

void path_buttons(PanelModel& m, UiActions& actions) {
  ImGui::InputDouble("t (s)", &m.edit.new_time, 0.5, 1.0, "%.2f");
  tip("Time of the next control point. Adding one moves it on by a second.");
  actions.add_point |= ImGui::Button("add point (P)");
  tip("Adds the current camera as a control point at time t (replaces one at the same t).");
  ImGui::SameLine();
  actions.remove_point |= ImGui::Button("remove");
  tip("Removes the selected control point.");
  ImGui::SameLine();
  actions.go_to_point |= ImGui::Button("go to");
  tip("Moves the camera to the selected control point.");
  point_list(m, actions);
  ImGui::InputText("path file", &m.edit.path_file);
  tip("Camera path file: 't px py pz tx ty tz fov' per line, shared with the headless farm.");
  actions.save_path |= ImGui::Button("save path");
  tip("Writes the control points to the path file.");
  ImGui::SameLine();
  actions.load_path |= ImGui::Button("load path");
  tip("Replaces the control points with the path file's.");
}

void playback(PanelModel& m, UiActions& actions) {
  AnimationPlayer& a = m.animation;
  // In the order of ServerCommand::Mode: kFrames, kAnimation, kRealtime.
  int mode = int(a.mode);
  ImGui::BeginDisabled(a.playing());
  if (ImGui::Combo("mode", &mode, "control points as frames\0animation (fps)\0real time\0")) {
    a.mode = AnimationMode(mode);
  }
  ImGui::EndDisabled();
  tip("The headless farm's --mode: frames = one refined frame per control point;\n"
      "animation = one refined frame every 1/fps seconds of path time (Catmull-Rom);\n"
      "realtime = the camera follows the path on the clock (preview quality).");
  ImGui::BeginDisabled(a.mode != AnimationMode::kAnimation);
  ImGui::InputDouble("fps", &a.fps, 1.0, 5.0, "%.2f");
  tip("Frames per second of path time in 'animation' mode.");
  ImGui::EndDisabled();
  if (a.fps < 0.01) a.fps = 0.01;
  ImGui::BeginDisabled(a.mode == AnimationMode::kRealtime);
  ImGui::Checkbox("render to files", &a.render_to_files);
  tip("Write every refined frame of a play to the pattern below.");
  ImGui::InputText("pattern", &a.file_pattern);
  tip("%04d becomes the frame number (as -o of the headless farm; without one, _%04d is\n"
      "added); the extension picks the format (.png .bmp .exr).");
  ImGui::EndDisabled();
  actions.toggle_play |= ImGui::Button(a.playing() ? "stop (Space)" : "play (Space)");
  tip("Plays the path in the chosen mode; the camera is yours again when it stops.");
  ImGui::SameLine();
  if (a.playing() && a.mode != AnimationMode::kRealtime) {
    ImGui::Text("frame %zu / %zu", a.current_frame() + 1, a.frame_count());
  } else {
    ImGui::TextDisabled("%zu frame(s), %.2f s", a.frame_count(), a.path.end() - a.path.start());
  }
}

void animation_section(PanelModel& m, UiActions& actions) {
  if (!ImGui::CollapsingHeader("Animation", ImGuiTreeNodeFlags_DefaultOpen)) return;
  path_buttons(m, actions);
  playback(m, actions);
}

void clients_table(const std::vector<ClientStatus>& clients) {
  if (clients.empty()) {
    ImGui::TextColored(ImVec4(1, 0.7f, 0.3f, 1), "no clients connected");
    tip("Start dtracer_client HOST PORT on a compute machine, or --local-clients K.");
    return;
  }
  if (!ImGui::BeginTable("clients", 3, ImGuiTableFlags_Borders | ImGuiTableFlags_SizingFixedFit)) {
    return;
  }
  ImGui::TableSetupColumn("id");
  ImGui::TableSetupColumn("address", ImGuiTableColumnFlags_WidthStretch);
  ImGui::TableSetupColumn("ready");
  ImGui::TableHeadersRow();
  for (const ClientStatus& c : clients) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::Text("%llu", static_cast<unsigned long long>(c.id));
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(c.peer.c_str());
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(c.ready ? "yes" : "loading");
  }
  ImGui::EndTable();
  tip("Connected clients. 'loading': still receiving the scene; it joins the next frame.");
}

void frame_status(const PanelModel& m) {
  const FrameStatus& f = m.frame;
  char overlay[64];
  std::snprintf(overlay, sizeof overlay, "%u / %u blocks", f.blocks_done, f.block_count);
  ImGui::ProgressBar(f.progress(), ImVec2(-FLT_MIN, 0), overlay);
  tip("Blocks of the current frame received so far.");
  ImGui::Text("%s frame, %s", f.preview ? "preview" : "refined",
              f.complete ? "complete" : "rendering");
  tip("Preview frames (while moving) are cheap; refined frames use the Render settings.");
  const RenderParams& p = m.settings.render;
  ImGui::Text("%.1f samples / pixel so far", double(f.samples) / (double(p.width) * p.height));
  tip("Camera samples received so far over the frame's pixels (a refinement pass counts\n"
      "from its first sample: it renders the frame again).");
  ImGui::Text("frame time %.2f s, %.3g samples/s", f.seconds, f.samples_per_second());
  tip("Since the frame began (or until it completed); camera samples per second over all\n"
      "clients.");
  if (const double rmse = f.estimated_rmse(); std::isfinite(rmse)) {
    ImGui::Text("estimated RMSE %.3g", rmse);
  } else {
    ImGui::TextUnformatted("estimated RMSE: none yet (pixels of one sample)");
  }
  tip("The error the received blocks are expected to have against the converged image:\n"
      "the root of the mean, over pixels, of each pixel's estimated variance of its mean\n"
      "(summed over R, G, B; linear radiance). The EXR's 'variance' channel holds it per pixel.");
  ImGui::Text("UI frame %.1f ms (longest while rendering %.1f ms)", m.timing.last_ms(),
              m.timing.max_ms());
  tip("Time the UI thread is busy per frame. Networking runs on its own thread.");
}

void status_section(const PanelModel& m) {
  if (!ImGui::CollapsingHeader("Status", ImGuiTreeNodeFlags_DefaultOpen)) return;
  clients_table(m.clients);
  frame_status(m);
  if (!m.message.empty()) {
    const ImVec4 color = m.message_is_error ? ImVec4(1, 0.4f, 0.4f, 1) : ImVec4(0.6f, 1, 0.6f, 1);
    ImGui::PushTextWrapPos(0.0f);
    ImGui::TextColored(color, "%s", m.message.c_str());
    ImGui::PopTextWrapPos();
  }
}

void shortcuts_section() {
  if (!ImGui::CollapsingHeader("Shortcuts")) return;
  if (!ImGui::BeginTable("keys", 2, ImGuiTableFlags_SizingFixedFit)) return;
  for (const auto& [keys, what] : shortcut_help()) {
    ImGui::TableNextRow();
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(keys);
    ImGui::TableNextColumn();
    ImGui::TextUnformatted(what);
  }
  ImGui::EndTable();
}

}  // namespace

void draw_panel(PanelModel& model, float width, UiActions& actions) {
  const ImGuiIO& io = ImGui::GetIO();
  ImGui::SetNextWindowPos(ImVec2(io.DisplaySize.x - width, 0.0f));
  ImGui::SetNextWindowSize(ImVec2(width, io.DisplaySize.y));
  const ImGuiWindowFlags flags =
      ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse;
  ImGui::Begin("dtracer", nullptr, flags);
  ImGui::TextUnformatted(model.scene_name.c_str());
  ImGui::SameLine();
  ImGui::TextDisabled("%ux%u", model.settings.render.width, model.settings.render.height);
  tip("Scene and render size (W H on the command line); the window size is separate.");
  ImGui::PushItemWidth(width * 0.5f);
  status_section(model);  // first: progress and clients stay in sight
  render_section(model.settings);
  display_section(model.settings);
  camera_section(model, actions);
  export_section(model, actions);
  animation_section(model, actions);
  shortcuts_section();
  ImGui::PopItemWidth();
  ImGui::End();
}

}  // namespace dtracer
