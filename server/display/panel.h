// The ImGui panel docked at the window's right edge: render settings,
// display, camera, export, animation and status, with a tooltip on every
// control. It edits the models it is given in place; what needs the
// application (saving, playing, ...) comes back as UiActions.
#pragma once

#include <string>
#include <vector>

#include "server/display/animation.h"
#include "server/display/camera.h"
#include "server/display/export.h"
#include "server/display/frames.h"
#include "server/display/input.h"
#include "server/display/settings.h"
#include "server/display/timing.h"
#include "server/farm/render_server.h"

namespace dtracer {

// Animation fields that are the panel's, not the player's.
struct AnimationEdit {
  double new_time = 0.0;  // where "Add point" puts the next control point
  int selected = -1;      // index into the path, -1 = none
  std::string path_file = "camera.path";
};

struct PanelModel {
  DisplaySettings& settings;
  CameraController& camera;
  ExportSettings& exports;
  AnimationPlayer& animation;
  AnimationEdit& edit;
  const FrameStatus& frame;
  const std::vector<ClientStatus>& clients;
  const UiTiming& timing;
  const std::string& scene_name;
  const std::string& message;  // the result of the last action
  bool message_is_error;
};

// `width` in window units; the panel spans the window's height.
void draw_panel(PanelModel& model, float width, UiActions& actions);

}  // namespace dtracer
