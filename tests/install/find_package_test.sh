#!/usr/bin/env bash
# Installs the build in BUILD_DIR into a fresh prefix, builds examples/plugin out of tree against it with
# find_package(maf), and runs an experiment that loads the plugin with the installed maf command.
# Usage: find_package_test.sh BUILD_DIR SOURCE_DIR WORK_DIR
set -euo pipefail
build="${1:?build dir}"
source="${2:?source dir}"
work="${3:?work dir}"
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
for f in bin/maf include/maf/plugin.hpp include/maf/swarm/controller.hpp lib/cmake/maf/mafConfig.cmake; do
  [[ -e "$work/prefix/$f" ]] || { echo "FAIL: the install has no $f" >&2; exit 1; }
done

# The package's targets: the SDK with the installed headers, the command; no library whose headers are not installed.
mkdir -p "$work/targets"
cat > "$work/targets/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(targets LANGUAGES CXX)
find_package(maf REQUIRED)
get_target_property(includes maf::sdk INTERFACE_INCLUDE_DIRECTORIES)
foreach(t maf::sdk maf::maf)
  if(NOT TARGET ${t})
    message(FATAL_ERROR "the package has no ${t}")
  endif()
endforeach()
foreach(t maf::runtime maf::comm maf::swarm maf::record maf::viewer maf::crazyflie maf::learning)
  if(TARGET ${t})
    message(FATAL_ERROR "the package exports ${t}, whose headers are not installed")
  endif()
endforeach()
if(NOT includes MATCHES "${CMAKE_PREFIX_PATH}/include")
  message(FATAL_ERROR "maf::sdk's include directories are ${includes}, not the installed include/")
endif()
CMAKE
cmake -S "$work/targets" -B "$work/targets-build" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null \
  || { echo "FAIL: the installed package's targets are not as documented" >&2; exit 1; }

# The consumer: the example plugin alone, as a plugin author's project, against the installed package only.
cp -r "$source/examples/plugin" "$work/plugin-src"
cmake -S "$work/plugin-src" -B "$work/plugin-build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/plugin-build" >/dev/null
plugin="$work/plugin-build/libmaf_example_plugin.so"
[[ -f "$plugin" ]] || { echo "FAIL: the plugin was not built" >&2; exit 1; }

cat > "$work/experiment.json" <<JSON
{
  "run": {"name": "installed", "clock": "virtual", "duration": 2},
  "plugins": ["$plugin"],
  "agents": [
    {"class_name": "CounterAgent",
     "params": {"config": {"agent_id": "c", "delay": 100}, "controller": {"class_name": "CounterController"}}},
    {"class_name": "VirtualDrone2D",
     "params": {"config": {"agent_id": "d", "initial_position": {"x": 0.3, "y": 0}},
                "controller": {"class_name": "HomingController", "params": {"config": {"home": {"x": 0, "y": 0}}}}}}
  ],
  "log_handlers": [{"class_name": "PositionLogger"}]
}
JSON
# The installed command, away from the build tree: it finds its libraries through its own RPATH.
(cd "$work" && env -u LD_LIBRARY_PATH "$work/prefix/bin/maf" run experiment.json --out "$work/run" --log-level warn)
ldd "$work/prefix/bin/maf" | grep libmaf_runtime | grep -q "=> $work/prefix/" \
  || { echo "FAIL: the installed maf does not use the installed libraries" >&2; ldd "$work/prefix/bin/maf" >&2; exit 1; }
last=$(tail -n 1 "$work/run/counter_c.csv")
[[ "$last" == *",20" ]] || { echo "FAIL: CounterAgent counted to '$last', expected 20 after 2 s at 10 Hz" >&2; exit 1; }
stops=$(grep -c ",d,.*,STOP$" "$work/run/positions.csv" || true)
[[ "$stops" -gt 0 ]] || { echo "FAIL: HomingController never reached home" >&2; exit 1; }
echo "install.find_package: installed, built the plugin out of tree, ran it ($last; $stops STOP rows)"
