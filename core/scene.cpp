// Placeholder: the iss-scene/1 reader lands with the scene issue.
#include "scene.hpp"

namespace iss {
SceneError::SceneError(const std::string& file, const std::string& json_path, const std::string& reason)
    : std::runtime_error(file + ": " + json_path + ": " + reason), file_(file), path_(json_path), reason_(reason) {}
int Scene::strand_index(const std::string& id) const {
  for (size_t k = 0; k < strands.size(); ++k)
    if (strands[k].id == id) return static_cast<int>(k);
  return -1;
}
Scene parse_scene(const std::string&, const std::string& file) { throw SceneError(file, "$", "scene reader not built yet"); }
Scene read_scene_file(const std::string& path) { throw SceneError(path, "$", "scene reader not built yet"); }
}  // namespace iss
