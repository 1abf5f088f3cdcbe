#include "core/loader/scene_config.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "core/util/error.h"

namespace dtracer {
namespace {

constexpr const char* kFile = "test.cfg";

// A loaded scene as the 3DS loader would leave it: two objects of one name,
// a 3DS camera, a 3DS light and materials, one of them twice.
Scene make_scene() {
  Scene scene;
  scene.objects = {{"lamp", 0, 2}, {"box", 2, 2}, {"box", 4, 1}};
  Material white;
  white.name = "white";
  white.diffuse = glm::vec3(0.5f);
  Material twin;
  twin.name = "twin";
  scene.materials = {white, twin, twin};
  Camera camera;
  camera.name = "Camera01";
  camera.position = {0, -10, 1};
  camera.target = {0, 0, 1};
  camera.fov_degrees = 50;
  camera.fov_axis = FovAxis::kHorizontal;
  scene.cameras = {camera};
  scene.active_camera = 0;
  PointLight light;
  light.name = "lamp1";
  light.intensity = glm::vec3(1.0f);
  scene.lights = {light};
  return scene;
}

std::string error_of(const std::string& config, Scene scene = make_scene()) {
  try {
    apply_config(scene, config, kFile);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

::testing::AssertionResult fails_at(const std::string& config, int line,
                                    const std::string& problem) {
  const std::string message = error_of(config);
  const std::string place = std::string(kFile) + ":" + std::to_string(line) + ": ";
  if (message.rfind(place, 0) == 0 && message.find(problem) != std::string::npos) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure()
         << "expected '" << place << "..." << problem << "...', got '" << message << "'";
}

void expect_vec3(const glm::vec3& actual, const glm::vec3& expected) {
  EXPECT_FLOAT_EQ(actual.x, expected.x);
  EXPECT_FLOAT_EQ(actual.y, expected.y);
  EXPECT_FLOAT_EQ(actual.z, expected.z);
}

TEST(SceneConfig, CreateCameraSetsEveryAttributeAndBecomesActive) {
  Scene scene = make_scene();
  apply_config(scene, "CREATE CAMERA\nname=view\nposition=1 2 3\ntarget=4 5 6\nfov=30\nup=0 1 0\n",
               kFile);
  ASSERT_EQ(scene.cameras.size(), 2u);
  const Camera& view = scene.cameras[1];
  EXPECT_EQ(view.name, "view");
  expect_vec3(view.position, {1, 2, 3});
  expect_vec3(view.target, {4, 5, 6});
  expect_vec3(view.up, {0, 1, 0});
  EXPECT_FLOAT_EQ(view.fov_degrees, 30);
  EXPECT_EQ(view.fov_axis, FovAxis::kVertical);
  EXPECT_EQ(scene.active_camera, 1);
}

TEST(SceneConfig, CreatedCameraDefaultsToUpZAndFov45) {
  Scene scene = make_scene();
  apply_config(scene, "CREATE CAMERA\nname=view\nposition=1 2 3\ntarget=4 5 6\n", kFile);
  expect_vec3(scene.cameras[1].up, {0, 0, 1});
  EXPECT_FLOAT_EQ(scene.cameras[1].fov_degrees, 45);
  EXPECT_EQ(scene.cameras[1].fov_axis, FovAxis::kVertical);
}

TEST(SceneConfig, FovOfA3dsCameraBecomesVertical) {
  Scene scene = make_scene();
  apply_config(scene, "MODIFY CAMERA\nname=Camera01\nfov=20\n", kFile);
  EXPECT_FLOAT_EQ(scene.cameras[0].fov_degrees, 20);
  EXPECT_EQ(scene.cameras[0].fov_axis, FovAxis::kVertical);
  expect_vec3(scene.cameras[0].position, {0, -10, 1});  // untouched
}

TEST(SceneConfig, ActiveCameraIsTheLastOneNamed) {
  Scene scene = make_scene();
  apply_config(scene,
               "CREATE CAMERA\nname=view\nposition=1 2 3\ntarget=4 5 6\n\n"
               "MODIFY CAMERA\nname=Camera01\nposition=0 -20 1\n",
               kFile);
  EXPECT_EQ(scene.active_camera, 0);
  apply_config(scene, "MODIFY CAMERA\nname=view\nfov=10\n", kFile);
  EXPECT_EQ(scene.active_camera, 1);
}

TEST(SceneConfig, ModifyLightSetsPositionAndIntensity) {
  Scene scene = make_scene();
  apply_config(scene, "MODIFY LIGHT\nname=lamp1\nposition=-3 -4 6\ncolor=60 50 40\n", kFile);
  expect_vec3(scene.lights[0].position, {-3, -4, 6});
  expect_vec3(scene.lights[0].intensity, {60, 50, 40});
}

TEST(SceneConfig, CreateLightAddsOne) {
  Scene scene = make_scene();
  apply_config(scene, "CREATE LIGHT\nname=lamp2\nposition=1 1 1\ncolor=2 2 2\n", kFile);
  ASSERT_EQ(scene.lights.size(), 2u);
  EXPECT_EQ(scene.lights[1].name, "lamp2");
  expect_vec3(scene.lights[1].intensity, {2, 2, 2});
}

TEST(SceneConfig, ModifyMaterialSetsEveryAttribute) {
  Scene scene = make_scene();
  apply_config(scene,
               "MODIFY MATERIAL\nname=white\ndiffuse=0.1 0.2 0.3\nspecular=0.4 0.5 0.6\n"
               "exponent=60\nreflection=0.25\nrefraction=0.5\nior=1.5\n",
               kFile);
  const Material& m = scene.materials[0];
  expect_vec3(m.diffuse, {0.1f, 0.2f, 0.3f});
  expect_vec3(m.specular, {0.4f, 0.5f, 0.6f});
  EXPECT_FLOAT_EQ(m.exponent, 60);
  EXPECT_FLOAT_EQ(m.reflection, 0.25f);
  EXPECT_FLOAT_EQ(m.refraction, 0.5f);
  EXPECT_FLOAT_EQ(m.ior, 1.5f);
}

TEST(SceneConfig, ModifyChangesEveryElementOfTheName) {
  Scene scene = make_scene();
  apply_config(scene, "MODIFY MATERIAL\nname=twin\nreflection=1\n", kFile);
  EXPECT_FLOAT_EQ(scene.materials[1].reflection, 1);
  EXPECT_FLOAT_EQ(scene.materials[2].reflection, 1);
  EXPECT_FLOAT_EQ(scene.materials[0].reflection, 0);
}

TEST(SceneConfig, CreateMaterialStartsFromDefaults) {
  Scene scene = make_scene();
  apply_config(scene, "CREATE MATERIAL\nname=new\nior=1.3\n", kFile);
  ASSERT_EQ(scene.materials.size(), 4u);
  EXPECT_FLOAT_EQ(scene.materials[3].ior, 1.3f);
  EXPECT_FLOAT_EQ(scene.materials[3].exponent, Material{}.exponent);
}

TEST(SceneConfig, AreaLightIsCreatedAndModified) {
  Scene scene = make_scene();
  apply_config(scene, "CREATE AREALIGHT\nname=box\nintensity=30\n", kFile);
  ASSERT_EQ(scene.area_lights.size(), 1u);
  EXPECT_EQ(scene.area_lights[0].name, "box");
  EXPECT_FLOAT_EQ(scene.area_lights[0].power, 30);
  apply_config(scene, "MODIFY AREALIGHT\nname=box\nintensity=12.5\n", kFile);
  EXPECT_FLOAT_EQ(scene.area_lights[0].power, 12.5f);
}

TEST(SceneConfig, AcceptsCrLfWhitespaceCommentsAndByteOrderMark) {
  Scene scene = make_scene();
  apply_config(scene,
               "\xEF\xBB\xBF# a comment\r\n"
               "  MODIFY   LIGHT  \r\n"
               "name = lamp1 \t\r\n"
               "# a comment does not end the object\r\n"
               "\tcolor= +7 8 9e0\r\n"
               "   \r\n"
               "MODIFY MATERIAL\r\n"
               "name=white\r\n"
               "ior=2",
               kFile);
  expect_vec3(scene.lights[0].intensity, {7, 8, 9});
  EXPECT_FLOAT_EQ(scene.materials[0].ior, 2);
}

TEST(SceneConfig, NameKeepsInnerSpaces) {
  Scene scene = make_scene();
  scene.materials[0].name = "Material #21";
  apply_config(scene, "MODIFY MATERIAL\nname=Material #21\nexponent=3\n", kFile);
  EXPECT_FLOAT_EQ(scene.materials[0].exponent, 3);
}

TEST(SceneConfig, EmptyConfigChangesNothing) {
  Scene scene = make_scene();
  apply_config(scene, "\n\n# only a comment\n", kFile);
  EXPECT_EQ(scene.cameras.size(), 1u);
  EXPECT_EQ(scene.active_camera, 0);
}

TEST(SceneConfig, ObjectWithAnErrorChangesNothing) {
  Scene scene = make_scene();
  EXPECT_THROW(
      apply_config(scene, "MODIFY MATERIAL\nname=white\ndiffuse=0.9 0.9 0.9\nior=0\n", kFile),
      InputError);
  expect_vec3(scene.materials[0].diffuse, glm::vec3(0.5f));
}

TEST(SceneConfig, EarlierObjectsStayAppliedWhenALaterOneFails) {
  Scene scene = make_scene();
  EXPECT_THROW(
      apply_config(scene, "MODIFY LIGHT\nname=lamp1\ncolor=3 3 3\n\nMODIFY LIGHT\n", kFile),
      InputError);
  expect_vec3(scene.lights[0].intensity, {3, 3, 3});
}

TEST(SceneConfigErrors, UnknownAttributeForTheKind) {
  EXPECT_TRUE(fails_at("MODIFY CAMERA\nname=Camera01\ncolor=1 1 1\n", 3,
                       "unknown CAMERA attribute 'color'"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nfov=10\n", 3, "unknown LIGHT attribute 'fov'"));
  EXPECT_TRUE(fails_at("MODIFY MATERIAL\nname=white\ncolor=1 1 1\n", 3,
                       "unknown MATERIAL attribute 'color'"));
  EXPECT_TRUE(
      fails_at("CREATE AREALIGHT\nname=box\npower=1\n", 3, "unknown AREALIGHT attribute 'power'"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nColor=1 1 1\n", 3, "unknown LIGHT attribute"));
}

TEST(SceneConfigErrors, ModifyOfAMissingName) {
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp9\ncolor=1 1 1\n", 2,
                       "MODIFY LIGHT 'lamp9': no light of that name (lights: 'lamp1')"));
  EXPECT_TRUE(fails_at("MODIFY CAMERA\nname=view\nfov=1\n", 2, "no camera of that name"));
  EXPECT_TRUE(fails_at("MODIFY MATERIAL\nname=black\nior=1\n", 2, "no material of that name"));
  EXPECT_TRUE(fails_at("MODIFY AREALIGHT\nname=box\nintensity=1\n", 2,
                       "no area light of that name (there are no area lights)"));
}

TEST(SceneConfigErrors, CreateOfAnExistingName) {
  EXPECT_TRUE(fails_at("\nCREATE LIGHT\nname=lamp1\nposition=0 0 0\ncolor=1 1 1\n", 3,
                       "CREATE LIGHT 'lamp1': a light of that name exists already (use MODIFY)"));
  EXPECT_TRUE(fails_at("CREATE CAMERA\nname=Camera01\nposition=0 0 0\ntarget=1 0 0\n", 2,
                       "exists already"));
  EXPECT_TRUE(fails_at("CREATE MATERIAL\nname=white\n", 2, "exists already"));
  EXPECT_TRUE(
      fails_at("CREATE AREALIGHT\nname=box\nintensity=1\n\n"
               "CREATE AREALIGHT\nname=box\nintensity=2\n",
               6, "exists already"));
}

TEST(SceneConfigErrors, BadNumbers) {
  EXPECT_TRUE(fails_at("MODIFY CAMERA\nname=Camera01\nfov=wide\n", 3, "'wide' is not a number"));
  EXPECT_TRUE(fails_at("MODIFY CAMERA\nname=Camera01\nfov=30deg\n", 3, "'30deg' is not a number"));
  EXPECT_TRUE(
      fails_at("MODIFY LIGHT\nname=lamp1\nposition=1,2,3\n", 3, "expected 3 numbers, got 1"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nposition=1 2\n", 3, "expected 3 numbers, got 2"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nposition=\n", 3, "expected 3 numbers, got 0"));
  EXPECT_TRUE(fails_at("MODIFY MATERIAL\nname=white\nior=1 2\n", 3, "expected 1 number, got 2"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nposition=1 inf 2\n", 3, "'inf' is not finite"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nposition=nan 0 2\n", 3, "'nan' is not finite"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\nposition=1e999 0 2\n", 3, "out of range"));
}

TEST(SceneConfigErrors, ValuesOutOfRange) {
  const std::string material = "MODIFY MATERIAL\nname=white\n";
  EXPECT_TRUE(fails_at(material + "reflection=1.5\n", 3, "reflection must be in [0, 1]"));
  EXPECT_TRUE(fails_at(material + "refraction=-0.1\n", 3, "refraction must be in [0, 1]"));
  EXPECT_TRUE(fails_at(material + "ior=0\n", 3, "ior must be > 0"));
  EXPECT_TRUE(fails_at(material + "ior=-1.5\n", 3, "ior must be > 0"));
  EXPECT_TRUE(fails_at(material + "exponent=-1\n", 3, "exponent must be >= 0"));
  EXPECT_TRUE(fails_at(material + "diffuse=0.5 -0.1 0.5\n", 3, "diffuse must be >= 0"));
  EXPECT_TRUE(fails_at(material + "specular=-1 0 0\n", 3, "specular must be >= 0"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\ncolor=1 -1 1\n", 3, "color must be >= 0"));
  EXPECT_TRUE(fails_at("CREATE AREALIGHT\nname=box\nintensity=-2\n", 3, "intensity must be >= 0"));
  const std::string camera = "MODIFY CAMERA\nname=Camera01\n";
  EXPECT_TRUE(fails_at(camera + "fov=0\n", 3, "fov must be in (0, 180) degrees"));
  EXPECT_TRUE(fails_at(camera + "fov=180\n", 3, "fov must be in (0, 180) degrees"));
  EXPECT_TRUE(fails_at(camera + "up=0 0 0\n", 3, "up must not be the zero vector"));
}

TEST(SceneConfigErrors, WholeObjectChecksNameTheObjectAtItsFirstLine) {
  EXPECT_TRUE(fails_at("\nMODIFY MATERIAL\nname=white\nreflection=0.6\nrefraction=0.5\n", 2,
                       "MODIFY MATERIAL 'white': reflection + refraction = 1.1 > 1"));
  EXPECT_TRUE(
      fails_at("MODIFY CAMERA\nname=Camera01\ntarget=0 -10 1\n", 1, "target equals position"));
  EXPECT_TRUE(
      fails_at("MODIFY CAMERA\nname=Camera01\nup=0 1 0\n", 1, "is parallel to the view direction"));
}

TEST(SceneConfigErrors, MissingOrBadName) {
  EXPECT_TRUE(fails_at("MODIFY MATERIAL\nreflection=0.5\n", 1, "MODIFY MATERIAL without name="));
  EXPECT_TRUE(fails_at("CREATE LIGHT\n\nname=x\n", 1, "CREATE LIGHT without name="));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=\n", 2, "name= is empty"));
  EXPECT_TRUE(
      fails_at("MODIFY LIGHT\nname=lamp1\nname=lamp1\n", 3, "name given twice (first at line 2)"));
}

TEST(SceneConfigErrors, MissingRequiredAttributesOnCreate) {
  EXPECT_TRUE(fails_at("CREATE CAMERA\nname=view\nposition=0 0 0\n", 1,
                       "CREATE CAMERA 'view' needs target="));
  EXPECT_TRUE(fails_at("CREATE LIGHT\nname=l\n", 1, "CREATE LIGHT 'l' needs position=, color="));
  EXPECT_TRUE(fails_at("CREATE AREALIGHT\nname=box\n", 1, "needs intensity="));
}

TEST(SceneConfigErrors, AreaLightNamingNoObject) {
  EXPECT_TRUE(fails_at("CREATE AREALIGHT\nname=ceiling\nintensity=1\n", 2,
                       "AREALIGHT 'ceiling' names no object (objects: 'lamp', 'box', 'box')"));
}

TEST(SceneConfigErrors, AttributeOutsideAnObject) {
  EXPECT_TRUE(fails_at("name=white\n", 1, "attribute 'name' outside an object"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\n\ncolor=1 1 1\n", 4,
                       "attribute 'color' outside an object"));
}

TEST(SceneConfigErrors, MalformedLines) {
  EXPECT_TRUE(fails_at("CREATE SPHERE\n", 1, "unknown object kind 'SPHERE'"));
  EXPECT_TRUE(fails_at("MODIFY\n", 1, "MODIFY without an object kind"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT lamp1\n", 1, "unexpected 'lamp1' after MODIFY LIGHT"));
  EXPECT_TRUE(fails_at("modify light\n", 1, "keywords are upper case (MODIFY)"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\ncolor 1 1 1\n", 3,
                       "expected attribute=value, CREATE or MODIFY, got 'color 1 1 1'"));
  EXPECT_TRUE(fails_at("MODIFY LIGHT\nname=lamp1\ncolor=1 1 1\ncolor=2 2 2\n", 4,
                       "'color' given twice (first at line 3)"));
}

TEST(SceneConfigErrors, LineNumbersCountCrLfLines) {
  EXPECT_TRUE(fails_at("# c\r\n\r\nMODIFY LIGHT\r\nname=lamp1\r\nfov=1\r\n", 5, "unknown LIGHT"));
}

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const std::filesystem::path path =
      std::filesystem::path(::testing::TempDir()) / (std::to_string(::getpid()) + "_" + name);
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

TEST(SceneConfigFile, AppliesAFileAndNamesItInErrors) {
  const std::filesystem::path good =
      write_temp("good.cfg", "MODIFY LIGHT\r\nname=lamp1\r\ncolor=5 5 5\r\n");
  Scene scene = make_scene();
  apply_config_file(scene, good);
  expect_vec3(scene.lights[0].intensity, {5, 5, 5});

  const std::filesystem::path bad = write_temp("bad.cfg", "MODIFY LIGHT\nname=lamp1\ncolor=x\n");
  try {
    apply_config_file(scene, bad);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()).rfind(bad.string() + ":3: ", 0), 0u) << error.what();
  }
  std::filesystem::remove(good);
  std::filesystem::remove(bad);
}

TEST(SceneConfigFile, MissingFileIsAnInputError) {
  Scene scene = make_scene();
  try {
    apply_config_file(scene, "/nonexistent/dir/scene.cfg");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/dir/scene.cfg: cannot open"),
              std::string::npos)
        << error.what();
  }
}

}  // namespace
}  // namespace dtracer
