#pragma once
// The classes of the example plugin, registered together by its MAF_PLUGIN entry (counter_plugin.cpp).

#include <maf/registry.hpp>

void register_homing_controller(maf::registry& registry);
