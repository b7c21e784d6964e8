// svkit mesh: not registered yet (the command is being written).
#include "commands.h"

namespace svkit::cli {

void add_mesh_command(CLI::App& /*app*/) {}

}  // namespace svkit::cli
