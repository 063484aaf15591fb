// The scene registry: every scene the service, the API, the CLI and the clients know, one
// line each. A scene folder engine/scenes/<name>/ defines `const Scene& <name>_scene()`.
#include "granular/scenes/scene.hpp"

// One line per scene, in the order GET /scenarios lists them.
#define GRANULAR_SCENES(X) \
  X(drum)                  \
  X(heap)                  \
  X(silo)

namespace granular::scenes {

#define GRANULAR_DECLARE_SCENE(name) const Scene& name##_scene();
GRANULAR_SCENES(GRANULAR_DECLARE_SCENE)
#undef GRANULAR_DECLARE_SCENE

const std::vector<const Scene*>& scene_registry() {
#define GRANULAR_LIST_SCENE(name) &name##_scene(),
  static const std::vector<const Scene*> all = {GRANULAR_SCENES(GRANULAR_LIST_SCENE)};
#undef GRANULAR_LIST_SCENE
  return all;
}

const Scene* find_scene(std::string_view name) {
  for (const Scene* s : scene_registry())
    if (s->name() == name) return s;
  return nullptr;
}

std::vector<std::string> scene_names() {
  std::vector<std::string> out;
  for (const Scene* s : scene_registry()) out.emplace_back(s->name());
  return out;
}

}  // namespace granular::scenes
