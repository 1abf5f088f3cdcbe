#include "server/display/input.h"

#include <imgui.h>

#include <algorithm>
#include <cmath>

#include "server/display/gl.h"

namespace dtracer {
namespace {

constexpr float kMoveSpeed = 0.25f;  // scene sizes per second
constexpr float kLookDegreesPerPixel = 0.2f;
constexpr float kOrbitDegreesPerPixel = 0.4f;
constexpr float kPanPerPixel = 0.001f;  // scene sizes
constexpr float kDollyPerWheelStep = 0.9f;

bool held(GLFWwindow* window, int key) {
  return glfwGetKey(window, key) == GLFW_PRESS;
}
bool held(GLFWwindow* window, int key, int other) {
  return held(window, key) || held(window, other);
}
bool pressed(int key) {
  return ImGui::IsKeyPressed(key, false);
}

// Held keys: (right, up, forward), each -1, 0 or 1.
glm::vec3 key_direction(GLFWwindow* window) {
  glm::vec3 d(0.0f);
  d.x = float(held(window, GLFW_KEY_D, GLFW_KEY_RIGHT)) -
        float(held(window, GLFW_KEY_A, GLFW_KEY_LEFT));
  d.y = float(held(window, GLFW_KEY_E, GLFW_KEY_PAGE_UP)) -
        float(held(window, GLFW_KEY_Q, GLFW_KEY_PAGE_DOWN));
  d.z =
      float(held(window, GLFW_KEY_W, GLFW_KEY_UP)) - float(held(window, GLFW_KEY_S, GLFW_KEY_DOWN));
  return d;
}

bool move_with_keys(GLFWwindow* window, double seconds, float speed, CameraController& camera) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.KeyCtrl) return false;  // Ctrl+key is a shortcut, not a move
  const glm::vec3 direction = key_direction(window);
  if (direction == glm::vec3(0.0f)) return false;
  float rate = kMoveSpeed * speed * (io.KeyShift ? 4.0f : 1.0f) * (io.KeyAlt ? 0.25f : 1.0f);
  // A stalled UI frame must not turn into a jump across the scene.
  const float dt = float(std::min(seconds, 0.1));
  camera.move(direction * (rate * dt));
  return true;
}

bool move_with_mouse(float speed, CameraController& camera) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.WantCaptureMouse) return false;
  const ImVec2 d = io.MouseDelta;
  const bool dragged = d.x != 0.0f || d.y != 0.0f;
  bool moved = false;
  if (io.MouseDown[0] && dragged) {
    camera.look(-d.x * kLookDegreesPerPixel, -d.y * kLookDegreesPerPixel);
    moved = true;
  } else if (io.MouseDown[1] && dragged) {
    camera.orbit(-d.x * kOrbitDegreesPerPixel, d.y * kOrbitDegreesPerPixel);
    moved = true;
  } else if (io.MouseDown[2] && dragged) {
    camera.pan(-d.x * kPanPerPixel * speed, d.y * kPanPerPixel * speed);
    moved = true;
  }
  if (io.MouseWheel != 0.0f) {
    camera.dolly(std::pow(kDollyPerWheelStep, io.MouseWheel));
    moved = true;
  }
  return moved;
}

void apply_setting_shortcuts(DisplaySettings& s) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.KeyCtrl) return;
  if (pressed(GLFW_KEY_1)) s.render.algorithm = Algorithm::kRayTracing;
  if (pressed(GLFW_KEY_2)) s.render.algorithm = Algorithm::kPathTracing;
  if (pressed(GLFW_KEY_EQUAL) || pressed(GLFW_KEY_KP_ADD)) s.render.range /= 1.25f;
  if (pressed(GLFW_KEY_MINUS) || pressed(GLFW_KEY_KP_SUBTRACT)) s.render.range *= 1.25f;
  if (pressed(GLFW_KEY_LEFT_BRACKET)) s.render.spp = std::max(1u, s.render.spp / 2);
  if (pressed(GLFW_KEY_RIGHT_BRACKET)) s.render.spp *= 2;
  if (pressed(GLFW_KEY_Z)) s.zoom = s.zoom == Zoom::kFit ? Zoom::kActual : Zoom::kFit;
  clamp_settings(s);
}

void read_action_shortcuts(UiActions& a) {
  const ImGuiIO& io = ImGui::GetIO();
  if (io.KeyCtrl) {
    a.save_frame |= pressed(GLFW_KEY_S);
    a.quit |= pressed(GLFW_KEY_Q);
    return;
  }
  a.reset_camera |= pressed(GLFW_KEY_R);
  a.screenshot |= pressed(GLFW_KEY_F12);
  a.add_point |= pressed(GLFW_KEY_P);
  a.toggle_play |= pressed(GLFW_KEY_SPACE);
  a.toggle_panel |= pressed(GLFW_KEY_TAB);
}

}  // namespace

void read_input(GLFWwindow* window, double seconds, CameraController& camera,
                DisplaySettings& settings, UiActions& actions) {
  const ImGuiIO& io = ImGui::GetIO();
  if (!io.WantCaptureKeyboard && !io.WantTextInput) {
    actions.camera_moved_by_user |= move_with_keys(window, seconds, settings.speed, camera);
    apply_setting_shortcuts(settings);
    read_action_shortcuts(actions);
  }
  actions.camera_moved_by_user |= move_with_mouse(settings.speed, camera);
}

const std::vector<std::pair<const char*, const char*>>& shortcut_help() {
  static const std::vector<std::pair<const char*, const char*>> help = {
      {"W S / Up Down", "move forward / back"},
      {"A D / Left Right", "move left / right"},
      {"Q E / PgDn PgUp", "move down / up"},
      {"Shift, Alt (held)", "move 4x faster, 4x slower"},
      {"left drag", "look around (turn the view)"},
      {"right drag", "orbit around the target"},
      {"middle drag", "pan"},
      {"wheel", "dolly towards / away from the target"},
      {"R", "reset the camera"},
      {"1 / 2", "ray tracing / path tracing"},
      {"[ / ]", "halve / double samples per pixel"},
      {"+ / -", "brighter / darker (range / 1.25, x 1.25)"},
      {"Z", "zoom: fit window / 1:1 pixels"},
      {"Tab", "show / hide the panel"},
      {"P", "add a control point at time t"},
      {"Space", "play / stop the animation"},
      {"Ctrl+S", "save the frame (Export settings)"},
      {"F12", "screenshot of the window"},
      {"Ctrl+Q", "quit"},
  };
  return help;
}

}  // namespace dtracer
