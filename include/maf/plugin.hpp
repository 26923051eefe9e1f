#pragma once
// Writing a plugin: a shared library that registers classes when an experiment lists it in `plugins`.
//
//   #include <maf/plugin.hpp>
//   MAF_PLUGIN(registry) {
//       registry.add<my_agent>("MyAgent", "what it does, in one line");
//   }
//
// MAF_PLUGIN defines the library's two C entry points:
//   int  maf_plugin_abi(void);                      returns MAF_PLUGIN_ABI_VERSION of the headers it was built with
//   void maf_register_plugin(maf::registry* r);     registers the classes; errors are thrown as exceptions
// maf refuses a library whose ABI version differs from its own.

#include "maf/registry.hpp"

// 10: rendezvous::get; 9: controller::memory_bytes, component::published_bytes; 8: no communicator::commit (the runtime
// stages), rendezvous; 7: decode_envelope in codecs, do_read_all_many; 6: tick barriers.
#define MAF_PLUGIN_ABI_VERSION 16

#define MAF_PLUGIN(registry_name)                                                                         \
    static void maf_plugin_body(::maf::registry& registry_name); /* NOLINT(bugprone-macro-parentheses) */ \
    extern "C" __attribute__((visibility("default"))) int maf_plugin_abi() {                              \
        return MAF_PLUGIN_ABI_VERSION;                                                                    \
    }                                                                                                     \
    extern "C" __attribute__((visibility("default"))) void maf_register_plugin(::maf::registry* r) {      \
        maf_plugin_body(*r);                                                                              \
    }                                                                                                     \
    static void maf_plugin_body(::maf::registry& registry_name) /* NOLINT(bugprone-macro-parentheses) */
