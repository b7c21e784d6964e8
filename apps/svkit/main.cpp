// svkit command-line program: dispatches to one subcommand per file.
// Exit codes: 0 ok, 1 usage error, 2 input/output or format error,
// 3 algorithm failure.
#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <new>
#include <string>

#include "cli_common.h"
#include "commands.h"
#include "svkit/error.h"

int main(int argc, char** argv) {
  CLI::App app{"svkit: point clouds to surfaces, objects and poses"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every command");
  app.footer(
      "Run 'svkit COMMAND --help' for the options of a command; lengths are in the units of the input (m for the "
      "shipped data).\nExit codes: 0 ok, 1 usage error (bad option or parameter), 2 input/output or format error, "
      "3 algorithm failure.");
  svkit::cli::add_info_command(app);
  svkit::cli::add_convert_command(app);
  svkit::cli::add_filter_command(app);
  svkit::cli::add_normals_command(app);
  svkit::cli::add_mesh_command(app);
  svkit::cli::add_stats_command(app);
  svkit::cli::add_synth_command(app);
  svkit::cli::add_render_command(app);
  svkit::cli::add_segment_command(app);
  svkit::cli::add_eval_command(app);
  svkit::cli::add_register_command(app);
  svkit::cli::add_localize_command(app);
  svkit::cli::add_view_command(app);
  svkit::cli::require_plain_unsigned(app);
  app.set_version_flag("--version", std::string("svkit ") + SVKIT_VERSION);
  // A first word that is no option and no command is named, with the list.
  if (argc > 1 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known |= sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "svkit: error: unknown command '" << argv[1] << "'; the commands are " << names
                << " (svkit --help)\n";
      return svkit::cli::kExitUsage;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return svkit::cli::kExitUsage;
  } catch (const svkit::InvalidArgument& e) {
    std::cerr << "svkit: error: " << e.what() << "\n";
    return svkit::cli::kExitUsage;
  } catch (const svkit::IoError& e) {
    std::cerr << "svkit: error: " << e.what() << "\n";
    return svkit::cli::kExitIo;
  } catch (const std::filesystem::filesystem_error& e) {
    std::cerr << "svkit: error: " << e.what() << "\n";
    return svkit::cli::kExitIo;
  } catch (const svkit::Error& e) {
    std::cerr << "svkit: error: " << e.what() << "\n";
    return svkit::cli::kExitAlgorithm;
  } catch (const std::bad_alloc&) {
    std::cerr << "svkit: error: out of memory\n";
    return svkit::cli::kExitAlgorithm;
  } catch (const std::exception& e) {
    std::cerr << "svkit: internal error: " << e.what() << "\n";
    return svkit::cli::kExitAlgorithm;
  }
  return svkit::cli::kExitOk;
}
