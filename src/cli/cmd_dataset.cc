#include "commands.h"
namespace stamo::cli {
void add_dataset_command(CLI::App&, GlobalOptions&) {}
}
