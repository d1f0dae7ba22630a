#include "commands.h"
namespace stamo::cli {
void add_bench_command(CLI::App&, GlobalOptions&) {}
}
