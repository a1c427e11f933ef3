// `aware bench accuracy`: the comparison suite's parts. A Suite (which scenes, methods, seeds and
// flight length) gives a deterministic run list; flights are `aware sim --clock sim` child
// processes, each leaving DIR/runs/ROW/METHOD/seedK/{metrics.json, status}; the report reads those
// files alone, so a suite flown in one go, in shards on one machine, or as a Slurm job array
// builds the same tables byte for byte.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace aware::tools::accuracy {

struct Suite {
  std::string suite = "quick";  // quick: 120 s segments; paper: the whole path of every scene
  std::string clock = "sim";
  std::string realism = "nominal";  // aware sim --realism (profile or file); suites fly nominal by default
  std::string reference = "static:500";  // the paired comparison's reference method
  std::string obs;                        // aware sim --obs for every flight (empty: the defaults)
  int seeds = 2;
  std::vector<std::string> methods;
  std::vector<std::string> scenes;  // families or map:PATH
  bool maps = true;                 // plus the three real maps in ../shared/maps
  double duration_s = 120.0;        // quick; paper flies --whole-path
  std::vector<std::string> skipped;  // methods that cannot fly here, with the reason
};

struct Row {
  std::string name, spec, path_file;
  bool procedural = false;  // one of the eight families (the summary rows average these)
};

struct Run {
  std::string row, spec, method, path_file, dir;
  std::uint64_t seed = 0;
  std::size_t index = 0;  // in the run list; shard I of N flies index % N == I
};

// "a,b,,c" -> {a, b, c}: the comma-separated lists of --methods and --scenes (and suite.txt).
std::vector<std::string> split_list(const std::string& s);
// A flight's files: the whole text, and a number or string of a flat metrics.json (NaN, "" if absent).
std::string slurp(const std::string& file);
double json_number(const std::string& json, const std::string& key);
std::string json_string(const std::string& json, const std::string& key);

// The defaults: the eight methods (aware only where a trained policy exists) and the scenes.
Suite default_suite();
// A scene name the suite can fly (a family or map:PATH); false with the one-line reason.
bool check_scene(const std::string& name, std::string* error);
// Rows: the scenes, then the maps with an expert path planned once into DIR/runs/NAME.path.txt
// (written atomically: shards planning at once write the same bytes).
bool make_rows(const Suite& s, const std::string& out_dir, std::vector<Row>* rows, std::string* error);
std::vector<Run> run_list(const Suite& s, const std::vector<Row>& rows, const std::string& out_dir);

// DIR/suite.txt: the suite's definition (key = value lines), so that shards, a resubmission and
// --merge fly and read the same run list. read_suite fails with a reason for a missing or bad file.
std::string suite_text(const Suite& s);
bool write_suite(const Suite& s, const std::string& out_dir, std::string* error);
bool read_suite(const std::string& out_dir, Suite* s, std::string* error);
// Rewrites DIR/suite.txt with s (a suite extended by --add-methods).
bool rewrite_suite(const Suite& s, const std::string& out_dir, std::string* error);

// A flight is done when its status file holds exit code 0 (flown) or 1 (flown, no estimate to
// evaluate); anything else (none, a crash, a kill) is flown again.
bool flight_done(const Run& r);

struct FlyResult {
  std::size_t flown = 0, kept = 0, failed = 0;
  double wall_s = 0.0;
};
// Flies runs not yet done, `jobs` at a time, writing each one's status file ("RC CPU_S").
FlyResult fly(const Suite& s, const std::vector<Run>& runs, int jobs, bool progress);

// Tables from the flights' files: ape_table.{md,csv,json}, flights.csv, and speed.json (CPU
// seconds per simulated second; the one file that depends on the machine). Lists missing flights
// in *missing. False with *error when nothing can be read.
bool write_report(const Suite& s, const std::vector<Row>& rows, const std::vector<Run>& runs,
                  const std::string& out_dir, std::vector<const Run*>* missing, std::string* error);

// Slurm: writes DIR/slurm/array.sbatch (one array task per shard that still has flights to fly)
// and submits it with sbatch; with wait, sbatch --wait. Returns the exit status.
struct SlurmOptions {
  int shards = 8;
  int cpus_per_task = 1;
  std::string partition, time_limit;
  bool wait = false;
};
int submit_slurm(const std::vector<Run>& runs, const std::string& out_dir, const SlurmOptions& o);

}  // namespace aware::tools::accuracy
