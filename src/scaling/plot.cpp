#include "scaling/plot.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace helica::scaling {

namespace {

// Runs argv without a shell (paths may hold spaces or quotes); returns the exit status.
int run_process(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // Unflushed output would be written twice: once by us, once by the child's copy of the buffer.
  std::fflush(stdout);
  std::fflush(stderr);
  const pid_t pid = fork();
  if (pid < 0) throw Error("plot: cannot start a process (fork failed)");
  if (pid == 0) {
    if (quiet) {
      if (FILE* f = std::freopen("/dev/null", "w", stderr)) (void)f;
      if (FILE* f = std::freopen("/dev/null", "w", stdout)) (void)f;
    }
    execvp(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool has_matplotlib(const std::string& python) {
  return run_process({python, "-c", "import matplotlib"}, true) == 0;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::string find_plot_script(const std::string& name, const std::string& source_dir) {
  namespace fs = std::filesystem;
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / name);
    candidates.push_back(exe.parent_path().parent_path() / name);
  }
  candidates.push_back(fs::path(source_dir.empty() ? std::string(HELICA_SCALING_SOURCE_DIR) : source_dir) / name);
  for (const auto& c : candidates) {
    if (fs::exists(c, ec)) return c.string();
  }
  std::string list;
  for (const auto& c : candidates) list += (list.empty() ? "" : ", ") + c.string();
  throw Error(fmt::format("plot: {} not found (looked in {})", name, list));
}

std::string find_python_with_matplotlib(const std::string& only) {
  std::vector<std::string> tried;
  if (!only.empty()) {
    if (has_matplotlib(only)) return only;
    tried.push_back(only);
  } else if (const char* env = std::getenv("HELICA_PYTHON"); env && *env) {
    if (has_matplotlib(env)) return env;
    tried.emplace_back(fmt::format("$HELICA_PYTHON={}", env));
  }
  for (const char* p : {"python3", "/usr/bin/python3"}) {
    if (!only.empty()) break;  // only the interpreter asked for
    if (has_matplotlib(p)) return p;
    tried.emplace_back(p);
  }
  throw Error(fmt::format("plot: no python3 with matplotlib found (tried {}); install Debian's "
                          "python3-matplotlib (apt install python3-matplotlib) or set HELICA_PYTHON to an "
                          "interpreter that has it",
                          fmt::join(tried, ", ")));
}

void write_comparison_plot(const std::string& prefix, const std::vector<PlotPoint>& points, const std::string& title) {
  if (points.empty()) throw Error("scale plot: nothing to plot");
  std::ostringstream csv;
  csv << "quantity,label,predicted,actual,unit,predicted_error,actual_error\n";
  const auto cell = [](double v) { return std::isfinite(v) ? fmt::format("{}", v) : std::string(); };
  for (const auto& p : points) {
    csv << csv_field(p.quantity) << ',' << csv_field(p.label) << ',' << fmt::format("{}", p.predicted) << ','
        << fmt::format("{}", p.actual) << ',' << csv_field(p.unit) << ',' << cell(p.predicted_error) << ','
        << cell(p.actual_error) << '\n';
  }
  const std::string data = prefix + ".csv";
  write_file_atomic(data, csv.str());
  run_plot_script(find_plot_script(), {data, prefix, title}, data);
}

void run_plot_script(const std::string& script, const std::vector<std::string>& args, const std::string& data,
                     const std::string& python) {
  const std::string interpreter = find_python_with_matplotlib(python);
  std::vector<std::string> argv = {interpreter, script};
  argv.insert(argv.end(), args.begin(), args.end());
  const int rc = run_process(argv, false);
  if (rc != 0) {
    throw Error(fmt::format("plot: {} {} failed (exit status {}); the data are in {}", interpreter, script, rc, data));
  }
}

}  // namespace helica::scaling
