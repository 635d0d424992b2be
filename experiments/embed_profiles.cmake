# Writes a C++ source that holds each bundled JSON file as a raw string. A robot
# profile experiments/robots/NAME.json is keyed "NAME" (for "base": "NAME"); any
# other bundled file experiments/DIR/NAME.json is keyed "DIR/NAME".
# Run by CMakeLists.txt with -DOUT=... -DFILES=...
set(body "// Generated from experiments/*/*.json; do not edit.\n#include \"experiments/config/config.h\"\n\nnamespace ddtune {\nconst std::vector<std::pair<std::string, std::string>>& bundled_profiles() {\n  static const std::vector<std::pair<std::string, std::string>> profiles = {\n")
string(REPLACE "|" ";" FILES "${FILES}")
foreach(f ${FILES})
  get_filename_component(name ${f} NAME_WE)
  get_filename_component(dir ${f} DIRECTORY)
  get_filename_component(dir ${dir} NAME)
  if(NOT dir STREQUAL "robots")
    set(name "${dir}/${name}")
  endif()
  file(READ ${f} content)
  string(APPEND body "    {\"${name}\", R\"ddtune_json(${content})ddtune_json\"},\n")
endforeach()
string(APPEND body "  };\n  return profiles;\n}\n}  // namespace ddtune\n")
file(WRITE ${OUT} "${body}")
