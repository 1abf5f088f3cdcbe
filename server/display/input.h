// Keyboard and mouse: camera moves from held keys and drags, and the
// shortcuts. ImGui gets first refusal: keys typed into a text field and drags
// that start on the panel never move the camera.
#pragma once

#include <utility>
#include <vector>

#include "server/display/camera.h"
#include "server/display/settings.h"

struct GLFWwindow;

namespace dtracer {

// What the user asked for in this UI frame, by button or by key.
struct UiActions {
  bool reset_camera = false;
  bool save_frame = false;
  bool screenshot = false;
  bool add_point = false;
  bool remove_point = false;
  bool go_to_point = false;
  bool toggle_play = false;
  bool save_path = false;
  bool load_path = false;
  bool toggle_panel = false;
  bool quit = false;
  bool camera_moved_by_user = false;  // keys, mouse or the panel's camera fields
};

// Moves `camera` from the keys held and the mouse, over `seconds` since the
// last UI frame, and applies the shortcuts that only change settings (range,
// spp, algorithm, zoom); the others land in `actions`.
void read_input(GLFWwindow* window, double seconds, CameraController& camera,
                DisplaySettings& settings, UiActions& actions);

// (keys, what they do), for the panel's help and docs/gui.md.
const std::vector<std::pair<const char*, const char*>>& shortcut_help();

}  // namespace dtracer
