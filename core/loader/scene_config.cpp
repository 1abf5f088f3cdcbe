#include "core/loader/scene_config.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <glm/geometric.hpp>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "core/scene/scene_validate.h"
#include "core/util/error.h"

namespace dtracer {
namespace {

constexpr std::string_view kWhitespace = " \t\r\v\f";
constexpr std::string_view kUtf8ByteOrderMark = "\xEF\xBB\xBF";
// A MODIFY of an unknown name lists this many known names as a hint.
constexpr size_t kMaxNamesInHint = 8;

enum class Action { kCreate, kModify };
enum class Kind { kCamera, kLight, kMaterial, kAreaLight };

struct Assignment {
  std::string key;
  std::string value;
  size_t line = 0;
};

// One CREATE/MODIFY object as written, before it is applied.
struct Block {
  Action action = Action::kCreate;
  Kind kind = Kind::kCamera;
  size_t line = 0;
  std::string name;
  size_t name_line = 0;  // 0 while no name= has been seen
  std::vector<Assignment> assignments;
};

std::string_view trim(std::string_view text) {
  const size_t begin = text.find_first_not_of(kWhitespace);
  if (begin == std::string_view::npos) return {};
  const size_t end = text.find_last_not_of(kWhitespace);
  return text.substr(begin, end - begin + 1);
}

std::vector<std::string_view> split_whitespace(std::string_view text) {
  std::vector<std::string_view> tokens;
  size_t pos = text.find_first_not_of(kWhitespace);
  while (pos != std::string_view::npos) {
    const size_t end = std::min(text.find_first_of(kWhitespace, pos), text.size());
    tokens.push_back(text.substr(pos, end - pos));
    pos = text.find_first_not_of(kWhitespace, end);
  }
  return tokens;
}

std::string upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

const char* keyword(Kind kind) {
  switch (kind) {
    case Kind::kCamera:
      return "CAMERA";
    case Kind::kLight:
      return "LIGHT";
    case Kind::kMaterial:
      return "MATERIAL";
    case Kind::kAreaLight:
      return "AREALIGHT";
  }
  return "";
}

const char* noun(Kind kind) {
  switch (kind) {
    case Kind::kCamera:
      return "camera";
    case Kind::kLight:
      return "light";
    case Kind::kMaterial:
      return "material";
    case Kind::kAreaLight:
      return "area light";
  }
  return "";
}

std::optional<Kind> parse_kind(std::string_view word) {
  for (Kind kind : {Kind::kCamera, Kind::kLight, Kind::kMaterial, Kind::kAreaLight}) {
    if (word == keyword(kind)) return kind;
  }
  return std::nullopt;
}

std::string describe(const Block& block) {
  return std::string(block.action == Action::kCreate ? "CREATE " : "MODIFY ") +
         keyword(block.kind) + " '" + block.name + "'";
}

// How one attribute is checked and applied to an element of type T.
template <class T>
struct AttributeSpec {
  std::string_view key;
  size_t components;
  // Returns the range violated by the values, or nullptr if they are fine.
  const char* (*range_problem)(std::span<const float>);
  void (*apply)(T&, std::span<const float>);
};

const char* any_finite(std::span<const float>) {
  return nullptr;
}

const char* nonnegative(std::span<const float> v) {
  return std::all_of(v.begin(), v.end(), [](float f) { return f >= 0.0f; }) ? nullptr
                                                                            : "must be >= 0";
}

const char* fraction(std::span<const float> v) {
  return v[0] >= 0.0f && v[0] <= 1.0f ? nullptr : "must be in [0, 1]";
}

const char* positive(std::span<const float> v) {
  return v[0] > 0.0f ? nullptr : "must be > 0";
}

const char* fov_range(std::span<const float> v) {
  return v[0] > 0.0f && v[0] < 180.0f ? nullptr : "must be in (0, 180) degrees";
}

const char* nonzero_vector(std::span<const float> v) {
  return v[0] != 0.0f || v[1] != 0.0f || v[2] != 0.0f ? nullptr : "must not be the zero vector";
}

glm::vec3 vec3_of(std::span<const float> v) {
  return {v[0], v[1], v[2]};
}

constexpr AttributeSpec<Camera> kCameraAttributes[] = {
    {"position", 3, any_finite,
     [](Camera& c, std::span<const float> v) { c.position = vec3_of(v); }},
    {"target", 3, any_finite, [](Camera& c, std::span<const float> v) { c.target = vec3_of(v); }},
    {"fov", 1, fov_range,
     [](Camera& c, std::span<const float> v) {
       c.fov_degrees = v[0];
       c.fov_axis = FovAxis::kVertical;
     }},
    {"up", 3, nonzero_vector, [](Camera& c, std::span<const float> v) { c.up = vec3_of(v); }},
};

constexpr AttributeSpec<PointLight> kLightAttributes[] = {
    {"position", 3, any_finite,
     [](PointLight& l, std::span<const float> v) { l.position = vec3_of(v); }},
    {"color", 3, nonnegative,
     [](PointLight& l, std::span<const float> v) { l.intensity = vec3_of(v); }},
};

constexpr AttributeSpec<Material> kMaterialAttributes[] = {
    {"reflection", 1, fraction, [](Material& m, std::span<const float> v) { m.reflection = v[0]; }},
    {"refraction", 1, fraction, [](Material& m, std::span<const float> v) { m.refraction = v[0]; }},
    {"ior", 1, positive, [](Material& m, std::span<const float> v) { m.ior = v[0]; }},
    {"diffuse", 3, nonnegative,
     [](Material& m, std::span<const float> v) { m.diffuse = vec3_of(v); }},
    {"specular", 3, nonnegative,
     [](Material& m, std::span<const float> v) { m.specular = vec3_of(v); }},
    {"exponent", 1, nonnegative, [](Material& m, std::span<const float> v) { m.exponent = v[0]; }},
};

constexpr AttributeSpec<AreaLight> kAreaLightAttributes[] = {
    {"intensity", 1, nonnegative, [](AreaLight& a, std::span<const float> v) { a.power = v[0]; }},
};

std::string element_problem(const Camera& c) {
  return camera_problem(c);
}
std::string element_problem(const PointLight& l) {
  return point_light_problem(l);
}
std::string element_problem(const Material& m) {
  return material_problem(m);
}
std::string element_problem(const AreaLight& a) {
  return area_light_power_problem(a.power);
}

// Applies config text; one instance per apply_config call.
class ConfigApplier {
 public:
  ConfigApplier(Scene& scene, const std::string& file_name)
      : scene_(scene), file_name_(file_name) {}

  void apply(std::string_view text) {
    if (text.starts_with(kUtf8ByteOrderMark)) text.remove_prefix(kUtf8ByteOrderMark.size());
    size_t line_number = 0;
    while (!text.empty()) {
      const size_t end = std::min(text.find('\n'), text.size());
      read_line(trim(text.substr(0, end)), ++line_number);
      text.remove_prefix(std::min(end + 1, text.size()));
    }
    finish_block();
  }

 private:
  [[noreturn]] void fail(size_t line, const std::string& problem) const {
    throw InputError(file_name_ + ":" + std::to_string(line) + ": " + problem);
  }

  void read_line(std::string_view line, size_t number) {
    if (line.empty()) {
      finish_block();
    } else if (line.front() == '#') {
      // A comment: skipped, and the current object goes on.
    } else if (is_header(line)) {
      finish_block();
      block_ = parse_header(line, number);
    } else {
      read_assignment(line, number);
    }
  }

  static bool is_header(std::string_view line) {
    const std::vector<std::string_view> words = split_whitespace(line);
    return words[0] == "CREATE" || words[0] == "MODIFY";
  }

  Block parse_header(std::string_view line, size_t number) const {
    const std::vector<std::string_view> words = split_whitespace(line);
    if (words.size() < 2) fail(number, std::string(words[0]) + " without an object kind");
    const std::optional<Kind> kind = parse_kind(words[1]);
    if (!kind) {
      fail(number, "unknown object kind '" + std::string(words[1]) +
                       "' (CAMERA, LIGHT, MATERIAL or AREALIGHT)");
    }
    if (words.size() > 2) {
      fail(number, "unexpected '" + std::string(words[2]) + "' after " + std::string(words[0]) +
                       " " + std::string(words[1]));
    }
    Block block;
    block.action = words[0] == "CREATE" ? Action::kCreate : Action::kModify;
    block.kind = *kind;
    block.line = number;
    return block;
  }

  void read_assignment(std::string_view line, size_t number) {
    const size_t equals = line.find('=');
    if (equals == std::string_view::npos) fail(number, not_an_assignment(line));
    const std::string key(trim(line.substr(0, equals)));
    const std::string value(trim(line.substr(equals + 1)));
    if (!block_) {
      fail(number, "attribute '" + key + "' outside an object (an object starts with " +
                       "CREATE or MODIFY)");
    }
    if (key == "name") {
      set_name(value, number);
      return;
    }
    for (const Assignment& earlier : block_->assignments) {
      if (earlier.key == key) {
        fail(number,
             "'" + key + "' given twice (first at line " + std::to_string(earlier.line) + ")");
      }
    }
    block_->assignments.push_back({key, value, number});
  }

  static std::string not_an_assignment(std::string_view line) {
    const std::vector<std::string_view> words = split_whitespace(line);
    const std::string first = upper(words[0]);
    if (first == "CREATE" || first == "MODIFY") {
      // Built by appending: GCC 12 falsely warns (-Wrestrict) about "'" + std::string here.
      std::string message(1, '\'');
      message.append(words[0]).append("': keywords are upper case (").append(first).append(")");
      return message;
    }
    return "expected attribute=value, CREATE or MODIFY, got '" + std::string(line) + "'";
  }

  void set_name(const std::string& value, size_t number) {
    if (block_->name_line != 0) {
      fail(number, "name given twice (first at line " + std::to_string(block_->name_line) + ")");
    }
    if (value.empty()) fail(number, "name= is empty");
    block_->name = value;
    block_->name_line = number;
  }

  void finish_block() {
    if (!block_) return;
    const Block block = std::move(*block_);
    block_.reset();
    if (block.name_line == 0) {
      fail(block.line, std::string(block.action == Action::kCreate ? "CREATE " : "MODIFY ") +
                           keyword(block.kind) + " without name=");
    }
    switch (block.kind) {
      case Kind::kCamera:
        apply_camera(block);
        break;
      case Kind::kLight:
        apply_block(scene_.lights, block, kLightAttributes, {"position", "color"}, PointLight{});
        break;
      case Kind::kMaterial:
        apply_block(scene_.materials, block, kMaterialAttributes, {}, Material{});
        break;
      case Kind::kAreaLight:
        apply_area_light(block);
        break;
    }
  }

  void apply_camera(const Block& block) {
    Camera fresh;
    fresh.fov_axis = FovAxis::kVertical;
    const std::vector<size_t> changed =
        apply_block(scene_.cameras, block, kCameraAttributes, {"position", "target"}, fresh);
    scene_.active_camera = static_cast<int32_t>(changed.front());
  }

  void apply_area_light(const Block& block) {
    if (block.action == Action::kCreate) {
      const bool names_object =
          std::any_of(scene_.objects.begin(), scene_.objects.end(),
                      [&](const Object& object) { return object.name == block.name; });
      if (!names_object) {
        fail(block.name_line, "AREALIGHT '" + block.name + "' names no object" +
                                  known_names_hint(scene_.objects, "objects"));
      }
    }
    apply_block(scene_.area_lights, block, kAreaLightAttributes, {"intensity"}, AreaLight{});
  }

  template <class T>
  static std::string known_names_hint(const std::vector<T>& elements, const char* plural) {
    if (elements.empty()) return std::string(" (there are no ") + plural + ")";
    std::string hint = std::string(" (") + plural + ": ";
    for (size_t i = 0; i < elements.size() && i < kMaxNamesInHint; ++i) {
      hint += (i ? ", '" : "'") + elements[i].name + "'";
    }
    return hint + (elements.size() > kMaxNamesInHint ? ", ...)" : ")");
  }

  // Checks the block against the elements of its kind and applies it. Returns
  // the indices of the elements it created or changed.
  template <class T, size_t N>
  std::vector<size_t> apply_block(std::vector<T>& elements, const Block& block,
                                  const AttributeSpec<T> (&specs)[N],
                                  std::initializer_list<std::string_view> required_on_create,
                                  T fresh) {
    std::vector<size_t> targets;
    for (size_t i = 0; i < elements.size(); ++i) {
      if (elements[i].name == block.name) targets.push_back(i);
    }
    check_targets(block, elements, targets);
    std::vector<T> changed;
    if (block.action == Action::kCreate) {
      fresh.name = block.name;
      changed.push_back(std::move(fresh));
    } else {
      for (size_t i : targets) changed.push_back(elements[i]);
    }
    for (const Assignment& assignment : block.assignments) {
      const AttributeSpec<T>& spec = find_spec(block, specs, assignment);
      const std::vector<float> values = parse_values(assignment, spec);
      for (T& element : changed) spec.apply(element, values);
    }
    if (block.action == Action::kCreate) check_required(block, required_on_create);
    for (const T& element : changed) {
      const std::string problem = element_problem(element);
      if (!problem.empty()) fail(block.line, describe(block) + ": " + problem);
    }
    if (block.action == Action::kCreate) {
      elements.push_back(std::move(changed.front()));
      return {elements.size() - 1};
    }
    for (size_t i = 0; i < targets.size(); ++i) elements[targets[i]] = std::move(changed[i]);
    return targets;
  }

  template <class T>
  void check_targets(const Block& block, const std::vector<T>& elements,
                     const std::vector<size_t>& targets) const {
    if (block.action == Action::kModify && targets.empty()) {
      const std::string plural = std::string(noun(block.kind)) + "s";
      fail(block.name_line, describe(block) + ": no " + noun(block.kind) + " of that name" +
                                known_names_hint(elements, plural.c_str()));
    }
    if (block.action == Action::kCreate && !targets.empty()) {
      fail(block.name_line, describe(block) + ": a " + noun(block.kind) +
                                " of that name exists already (use MODIFY)");
    }
  }

  void check_required(const Block& block, std::initializer_list<std::string_view> required) const {
    std::string missing;
    for (std::string_view key : required) {
      const bool given = std::any_of(block.assignments.begin(), block.assignments.end(),
                                     [&](const Assignment& a) { return a.key == key; });
      if (!given) missing += (missing.empty() ? "" : ", ") + std::string(key) + "=";
    }
    if (!missing.empty()) fail(block.line, describe(block) + " needs " + missing);
  }

  template <class T, size_t N>
  const AttributeSpec<T>& find_spec(const Block& block, const AttributeSpec<T> (&specs)[N],
                                    const Assignment& assignment) const {
    for (const AttributeSpec<T>& spec : specs) {
      if (spec.key == assignment.key) return spec;
    }
    std::string known;
    for (const AttributeSpec<T>& spec : specs) {
      known += (known.empty() ? "" : ", ") + std::string(spec.key);
    }
    fail(assignment.line, "unknown " + std::string(keyword(block.kind)) + " attribute '" +
                              assignment.key + "' (" + keyword(block.kind) + " has name, " + known +
                              ")");
  }

  template <class T>
  std::vector<float> parse_values(const Assignment& assignment,
                                  const AttributeSpec<T>& spec) const {
    const std::vector<std::string_view> words = split_whitespace(assignment.value);
    const std::string what = assignment.key + "=" + assignment.value;
    if (words.size() != spec.components) {
      fail(assignment.line, what + ": expected " + std::to_string(spec.components) +
                                (spec.components == 1 ? " number" : " numbers") + ", got " +
                                std::to_string(words.size()));
    }
    std::vector<float> values;
    for (std::string_view word : words) values.push_back(parse_number(word, assignment.line, what));
    if (const char* problem = spec.range_problem(values)) {
      fail(assignment.line, what + ": " + assignment.key + " " + problem);
    }
    return values;
  }

  float parse_number(std::string_view word, size_t line, const std::string& what) const {
    std::string_view digits = word;
    if (digits.size() > 1 && digits.front() == '+') digits.remove_prefix(1);
    float value = 0.0f;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (error == std::errc::result_out_of_range) {
      fail(line, what + ": '" + std::string(word) + "' is out of range");
    }
    if (error != std::errc() || end != digits.data() + digits.size()) {
      fail(line, what + ": '" + std::string(word) + "' is not a number");
    }
    if (!std::isfinite(value)) fail(line, what + ": '" + std::string(word) + "' is not finite");
    return value;
  }

  Scene& scene_;
  const std::string& file_name_;
  std::optional<Block> block_;
};

}  // namespace

void apply_config(Scene& scene, std::string_view text, const std::string& file_name) {
  ConfigApplier(scene, file_name).apply(text);
}

void apply_config_file(Scene& scene, const std::filesystem::path& config) {
  std::ifstream in(config, std::ios::binary);
  if (!in) {
    throw InputError(config.string() + ": cannot open config file: " + std::strerror(errno));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw InputError(config.string() + ": cannot read config file");
  apply_config(scene, text.str(), config.string());
}

}  // namespace dtracer
