# Writes a C++ source that holds each bundled robot profile as a raw string,
# keyed by its file name without ".json". Run by CMakeLists.txt.
set(body "// Generated from experiments/robots/*.json; do not edit.\n#include \"experiments/config.h\"\n\nnamespace ddtune {\nconst std::vector<std::pair<std::string, std::string>>& bundled_profiles() {\n  static const std::vector<std::pair<std::string, std::string>> profiles = {\n")
foreach(f ${FILES})
  get_filename_component(name ${f} NAME_WE)
  file(READ ${f} content)
  string(APPEND body "    {\"${name}\", R\"ddtune_json(${content})ddtune_json\"},\n")
endforeach()
string(APPEND body "  };\n  return profiles;\n}\n}  // namespace ddtune\n")
file(WRITE ${OUT} "${body}")
