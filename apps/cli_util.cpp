#include "cli_util.h"

#include <cstdio>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "bimloc/core/text.h"
#include "bimloc/model/diagnostics.h"

namespace bimloc::apps {

std::vector<double> numbers(const std::string& text, std::size_t n, const char* option) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    double v = 0;
    if (!core::parse_number(core::trim(item), v))
      throw std::invalid_argument(std::string(option) + ": '" + text + "' is not a list of finite numbers");
    out.push_back(v);
  }
  if (out.size() != n)
    throw std::invalid_argument(std::string(option) + ": expected " + std::to_string(n) + " comma-separated numbers");
  return out;
}

int parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    std::cerr << "bimloc " << app.get_name() << ": " << e.what() << "\n"
              << "Run 'bimloc " << app.get_name() << " --help' for usage.\n";
    return kExitUsage;
  }
  return -1;
}

void add_quiet_flag(CLI::App& app, bool& quiet) { app.add_flag("--quiet", quiet, "no progress on stderr"); }

core::ProgressOptions progress_options(bool quiet) {
  core::ProgressOptions o;
  o.quiet = quiet;
  return o;
}

void error(const std::string& message) { std::cerr << "bimloc: error: " << message << "\n"; }
void warning(const std::string& message) { std::cerr << "bimloc: warning: " << message << "\n"; }

int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const model::ReadError& e) {
    error(e.what());
    return kExitData;
  } catch (const std::invalid_argument& e) {
    error(e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    error(e.what());
    return kExitData;
  }
}

}  // namespace bimloc::apps

// ---- model loading -------------------------------------------------------------------------------
#include "bimloc/model/citygml_reader.h"

#include "model_io.h"

namespace bimloc::apps {

model::Building load_model(const std::string& path) {
  model::Building b = model::read_citygml(path);
  constexpr std::size_t kShown = 50;
  const auto& items = b.diagnostics.items;
  for (std::size_t i = 0; i < items.size() && i < kShown; ++i) {
    std::cerr << "bimloc: " << (items[i].severity == model::Severity::Error ? "error" : "warning") << ": "
              << items[i].format() << "\n";
  }
  if (b.diagnostics.total() > kShown) {
    std::cerr << "bimloc: ... " << (b.diagnostics.total() - kShown) << " more (see --json for the full list)\n";
  }
  return b;
}

std::string object_label(const model::Building& b, model::ObjectId id) {
  const model::CityObject& o = b.object(id);
  if (!o.gml_id.empty()) return o.gml_id;
  return std::string(model::to_string(o.cls)) + "#" + std::to_string(id.value);
}

}  // namespace bimloc::apps
