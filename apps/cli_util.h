// Conventions shared by the subcommands (ARCHITECTURE.md, "CLI conventions"; outside the repository).
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "bimloc/core/progress.h"

namespace bimloc::apps {

constexpr int kExitOk = 0;
constexpr int kExitData = 1;
constexpr int kExitUsage = 2;

// JSON on stdout: a file name that is not UTF-8 prints with U+FFFD instead of throwing after the
// outputs were written.
constexpr auto kJsonReplaceInvalidUtf8 = nlohmann::json::error_handler_t::replace;

// Parses argv with CLI11; returns -1 when the command should go on, otherwise the exit code
// (0 after --help, 2 after a usage error, with the message on stderr).
int parse(CLI::App& app, int argc, char** argv);

// Runs body, turning exceptions into messages on stderr: model::ReadError and std::runtime_error
// are bad data (exit 1), std::invalid_argument is a usage error (exit 2).
int guarded(const std::function<int()>& body);

// Runs an Options::check() for options the command line set. Its message names the struct and the
// field (`SampleOptions: density must be > 0`); the one thrown here names the option instead
// (`--density must be > 0`), a usage error. fields: {field, option}.
using OptionNames = std::vector<std::pair<std::string, std::string>>;
void check_options(const std::function<void()>& check, const OptionNames& fields);

// "a,b,c" -> exactly n numbers; std::invalid_argument naming the option otherwise (a usage error).
// Each value within ±max_abs (the default, 100 km, bounds positions in a building's local frame).
std::vector<double> numbers(const std::string& text, std::size_t n, const char* option, double max_abs = 1e5);

// --quiet: no progress on stderr (progress shows only for work that runs past a second).
void add_quiet_flag(CLI::App& app, bool& quiet);
core::ProgressOptions progress_options(bool quiet);

// "bimloc: error: ..." on stderr.
// `bimloc NAME SUB ...`: runs the subcommand argv[1] names (its argv starting there); usage on stderr and
// exit 2 without one or for an unknown one, on stdout and exit 0 for --help.
struct Subcommand {
  const char* name;
  int (*run)(int, char**);
};
int run_subcommands(const char* command, const std::string& usage, const std::vector<Subcommand>& subcommands, int argc,
                    char** argv);

void error(const std::string& message);
void warning(const std::string& message);

}  // namespace bimloc::apps
