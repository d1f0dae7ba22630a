#include "commands.h"
namespace stamo::cli {
void add_collect_command(CLI::App&, GlobalOptions&) {}
}
