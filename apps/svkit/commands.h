#pragma once
// One function per subcommand, each in its own cmd_<name>.cpp. A command adds
// its options to `app` and sets a callback that parses -> validates -> calls
// the library -> writes outputs. Errors are thrown (svkit::Error kinds) and
// mapped to exit codes in main.cpp.
#include <CLI/CLI.hpp>

namespace svkit::cli {

void add_info_command(CLI::App& app);
void add_convert_command(CLI::App& app);
void add_filter_command(CLI::App& app);
void add_normals_command(CLI::App& app);
void add_mesh_command(CLI::App& app);
void add_stats_command(CLI::App& app);
void add_synth_command(CLI::App& app);
void add_render_command(CLI::App& app);
void add_segment_command(CLI::App& app);
void add_eval_command(CLI::App& app);
void add_register_command(CLI::App& app);
void add_localize_command(CLI::App& app);
void add_view_command(CLI::App& app);

}  // namespace svkit::cli
