#include "teleop/runner/sweep.hpp"

#include <unistd.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "teleop/core/error.hpp"
#include "teleop/core/signals.hpp"
#include "teleop/core/file.hpp"
#include "teleop/core/config.hpp"
#include "teleop/setup/parse.hpp"
#include "teleop/core/time.hpp"
#include "teleop/runner/live.hpp"
#include "teleop/runner/run.hpp"
#include "teleop/runner/status.hpp"
#include "teleop/node/summary.hpp"

namespace teleop::runner {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string scalar_text(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  YAML::Emitter em;
  em << YAML::Flow << n;
  return em.c_str();
}

std::string fill(const std::string& tmpl, const std::string& value) {
  std::string out = tmpl;
  for (std::size_t pos; (pos = out.find("{}")) != std::string::npos;) out.replace(pos, 2, value);
  return out;
}

SweepAxis parse_axis(const YAML::Node& a, std::size_t i) {
  const std::string where = "axes[" + std::to_string(i) + "]";
  if (!a.IsMap()) throw core::ConfigError::at(where, "expected a map with key/name and values");
  SweepAxis ax;
  core::ConfigNode n(a, where);
  const std::string key = n.get_string("key", "");
  ax.name = n.get_string("name", key);
  if (ax.name.empty()) throw core::ConfigError::at(where, "needs `key:` (a config key) or `name:` with `set:`");
  auto vals = n.get_node("values");
  if (!vals || !vals->IsSequence()) throw core::ConfigError("axis '" + ax.name + "': `values` must be a list");
  if (vals->size() == 0) throw core::ConfigError("axis '" + ax.name + "': empty axis (no values)");
  for (const auto& v : *vals) ax.values.push_back(scalar_text(v));
  if (auto set = n.get_node("set")) {
    if (!set->IsMap()) throw core::ConfigError("axis '" + ax.name + "': `set` must be a map key -> template");
    for (auto it = set->begin(); it != set->end(); ++it) ax.templated.emplace_back(it->first.Scalar(), scalar_text(it->second));
  } else {
    if (key.empty()) throw core::ConfigError("axis '" + ax.name + "': needs `key:` or `set:`");
    ax.templated.emplace_back(key, "");
  }
  n.finish();
  return ax;
}

std::string override_for(const std::string& key, const std::string& tmpl, const std::string& value) {
  if (tmpl.empty()) return key + "=" + value;
  return key + "=" + fill(tmpl, value);
}

// `base:` (a file, relative to the sweep file) or `base_config:` (inline) into plan.base.
void load_base(core::ConfigNode& top, const std::string& sweep_path, SweepPlan& plan) {
  if (auto inl = top.get_node("base_config")) {
    plan.base = setup::make_draft(*inl);
    return;
  }
  const std::string base = top.get_string("base", "");
  if (base.empty()) throw core::ConfigError(sweep_path + ": needs `base:` (an experiment file) or `base_config:`");
  const fs::path dir = fs::path(sweep_path).parent_path();
  plan.base_path = fs::path(base).is_absolute() ? base : (dir / base).string();
  YAML::Node base_root = core::load_yaml_file(plan.base_path);
  // A trace (or credentials) named in the base file is relative to that file, as in `teleop run`.
  setup::absolutize_paths(base_root, fs::path(plan.base_path).parent_path());
  plan.base = setup::make_draft(base_root);
}

// mode grid: every combination of the axes' values, the last axis varying fastest.
void grid_points(SweepPlan& plan) {
  std::size_t total = 1;
  for (const auto& a : plan.axes) total *= a.values.size();
  if (total > 100000) throw core::ConfigError::at("axes", "the grid has " + std::to_string(total) + " points (limit 100000)");
  for (std::size_t p = 0; p < total; ++p) {
    SweepPoint pt;
    pt.index = p;
    std::size_t rem = p;
    for (std::size_t ai = plan.axes.size(); ai-- > 0;) {
      const auto& ax = plan.axes[ai];
      const std::size_t vi = rem % ax.values.size();
      rem /= ax.values.size();
      pt.values.insert(pt.values.begin(), ax.values[vi]);
      // Axes are visited last to first, so each axis's block goes in front, its keys in order.
      std::vector<std::string> block;
      for (const auto& [k, t] : ax.templated) block.push_back(override_for(k, t, ax.values[vi]));
      pt.overrides.insert(pt.overrides.begin(), block.begin(), block.end());
    }
    plan.points.push_back(pt);
  }
}

// mode list: `points:`, each a map axis -> value.
void list_points(core::ConfigNode& top, SweepPlan& plan) {
  auto pts = top.get_node("points");
  if (!pts || !pts->IsSequence() || pts->size() == 0) throw core::ConfigError::at("points", "mode list needs a non-empty list");
  for (std::size_t p = 0; p < pts->size(); ++p) {
    SweepPoint pt;
    pt.index = p;
    const YAML::Node& m = (*pts)[p];
    if (!m.IsMap()) throw core::ConfigError::at("points[" + std::to_string(p) + "]", "expected a map axis -> value");
    for (const auto& ax : plan.axes) {
      if (!m[ax.name]) throw core::ConfigError::at("points[" + std::to_string(p) + "]", "no value for axis '" + ax.name + "'");
      pt.values.push_back(scalar_text(m[ax.name]));
      for (const auto& [k, t] : ax.templated) pt.overrides.push_back(override_for(k, t, pt.values.back()));
    }
    plan.points.push_back(pt);
  }
}

// The axis whose key a config error mentions, if any: the key itself or, for an unknown key below
// a known map ("unknown key 'scheme.gains.link9'" for scheme.gains.link9.kp), its longest parent
// path of two or more parts that the message mentions. "" when none does.
std::string axis_named_in(const SweepPlan& plan, const std::string& what) {
  std::string axis;
  std::size_t best = 0;
  for (const auto& ax : plan.axes) {
    for (const auto& [k, t] : ax.templated) {
      for (std::string p = k; p.find('.') != std::string::npos; p = p.substr(0, p.rfind('.'))) {
        if (p.size() > best && what.find(p) != std::string::npos) {
          best = p.size();
          axis = ax.name;
        }
      }
    }
  }
  return axis;
}

// Parses one point's config, so a bad axis fails before any run starts; the error names the axis.
void validate_point(const SweepPlan& plan, const SweepPoint& pt) {
  setup::ConfigDraft cfg = plan.base;
  for (const auto& o : plan.common_overrides) cfg.apply_override(o);
  for (std::size_t ai = 0, oi = 0; ai < plan.axes.size(); ++ai) {
    for (std::size_t k = 0; k < plan.axes[ai].templated.size(); ++k, ++oi) {
      try {
        cfg.apply_override(pt.overrides[oi]);
      } catch (const core::ConfigError& e) {
        throw core::ConfigError("axis '" + plan.axes[ai].name + "': " + e.what());
      }
    }
  }
  try {
    (void)cfg.parse();
  } catch (const core::ConfigError& e) {
    const std::string axis = axis_named_in(plan, e.what());
    throw core::ConfigError((axis.empty() ? std::string("sweep point ") + pt.id : "axis '" + axis + "' (point " + pt.id + ")") +
                            ": " + e.what());
  }
}

}  // namespace

SweepPlan plan_sweep(const std::string& sweep_path) {
  SweepPlan plan;
  YAML::Node root = core::load_yaml_file(sweep_path);
  core::ConfigNode top(root, "");
  load_base(top, sweep_path, plan);
  if (auto set = top.get_node("set")) {
    if (!set->IsMap()) throw core::ConfigError::at("set", "expected a map key -> value");
    for (auto it = set->begin(); it != set->end(); ++it) {
      plan.common_overrides.push_back(it->first.Scalar() + "=" + scalar_text(it->second));
    }
  }
  const std::string mode = top.get_enum("mode", "grid", {"grid", "list"});
  auto axes = top.get_node("axes");
  if (!axes || !axes->IsSequence() || axes->size() == 0) throw core::ConfigError::at("axes", "need a non-empty list of axes");
  for (std::size_t i = 0; i < axes->size(); ++i) plan.axes.push_back(parse_axis((*axes)[i], i));
  if (mode == "grid") {
    grid_points(plan);
    top.accept("points");
  } else {
    list_points(top, plan);
  }
  top.finish();

  char id[16];
  for (auto& pt : plan.points) {
    std::snprintf(id, sizeof id, "p%04zu", pt.index);
    pt.id = id;
  }
  for (const auto& pt : plan.points) validate_point(plan, pt);
  return plan;
}

namespace {

std::string csv_cell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
  if (v.is_number()) {
    std::ostringstream os;
    os.precision(10);
    os << v.get<double>();
    return os.str();
  }
  std::string s = v.is_string() ? v.get<std::string>() : v.dump();
  if (s.find_first_of(",\"\n") != std::string::npos) {
    std::string q = "\"";
    for (char c : s) q += (c == '"') ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
    return q + "\"";
  }
  return s;
}

json at(const json& j, std::initializer_list<const char*> path) {
  const json* cur = &j;
  for (const char* p : path) {
    if (!cur->is_object() || !cur->contains(p)) return nullptr;
    cur = &(*cur)[p];
  }
  return *cur;
}

bool is_done(const std::string& pdir);

void write_summary(const SweepPlan& plan, const std::string& out_dir) {
  std::ostringstream os;
  os << "point,status";
  for (const auto& a : plan.axes) os << "," << csv_cell(a.name);
  os << ",scheme,tracking_rms,tracking_max,tracking_unit,force_rms,rtt_p50_ms,rtt_p99_ms,one_way_m2s_p50_ms,"
        "one_way_s2m_p50_ms,loss_m2s,loss_s2m,overruns_master,overruns_slave,faults,energy_channel_J,stable,"
        "stability_reason,dir,cause\n";
  for (const auto& pt : plan.points) {
    const std::string pdir = out_dir + "/" + pt.id;
    std::ifstream mj(pdir + "/metrics.json");
    json m;
    std::string status = "pending", cause;
    if (mj) m = json::parse(mj, nullptr, false);  // also a failed run's partial figures
    if (is_done(pdir)) {
      status = "done";
    } else if (fs::exists(pdir + "/FAILED")) {
      status = "failed";
      std::ifstream f(pdir + "/FAILED");
      std::getline(f, cause);
    }
    os << pt.id << "," << status;
    for (const auto& v : pt.values) os << "," << csv_cell(v);
    os << "," << csv_cell(at(m, {"scheme"})) << "," << csv_cell(at(m, {"tracking", "rms"})) << ","
       << csv_cell(at(m, {"tracking", "max"})) << "," << csv_cell(at(m, {"tracking", "unit"})) << ","
       << csv_cell(at(m, {"force", "rms"})) << "," << csv_cell(at(m, {"rtt_ms", "p50"})) << ","
       << csv_cell(at(m, {"rtt_ms", "p99"})) << "," << csv_cell(at(m, {"one_way_ms", "m2s", "p50"})) << ","
       << csv_cell(at(m, {"one_way_ms", "s2m", "p50"})) << "," << csv_cell(at(m, {"loss", "m2s"})) << ","
       << csv_cell(at(m, {"loss", "s2m"})) << "," << csv_cell(at(m, {"overruns", "master"})) << ","
       << csv_cell(at(m, {"overruns", "slave"})) << ","
       << (m.is_object() && m.contains("faults") ? std::to_string(m["faults"].size()) : std::string()) << ","
       << csv_cell(at(m, {"energy", "channel_J"})) << "," << csv_cell(at(m, {"stable"})) << ","
       << csv_cell(at(m, {"stability_reason"})) << "," << pt.id << "," << csv_cell(json(cause)) << "\n";
  }
  core::write_file_atomic(out_dir + "/summary.csv", os.str());
}

// "host.pid": names this process's temporary files in a directory that other machines share.
std::string process_tag() {
  char host[256] = "host";
  if (gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "host");
  host[sizeof host - 1] = '\0';
  return std::string(host) + "." + std::to_string(getpid());
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// DIR/sweep.yaml records what was run. Shards and the merge share DIR, so a different sweep file
// there means the point ids would name other settings: refuse instead of mixing two sweeps.
void record_sweep_file(const SweepRequest& req, bool shared) {
  const std::string text = slurp(req.sweep_path), copy = req.out_dir + "/sweep.yaml";
  if (shared && fs::exists(copy) && slurp(copy) != text) {
    throw core::ConfigError("--out " + req.out_dir + ": its sweep.yaml differs from " + req.sweep_path +
                            " (a different sweep ran there; point ids would not match): use a new --out");
  }
  core::write_file_atomic(copy, text);
}

// Finished = a metrics.json of a completed run. An interrupted or crashed live run also leaves
// one (explained, `completed: false`): that point is not finished; a resume redoes it.
bool is_done(const std::string& pdir) {
  std::ifstream in(pdir + "/metrics.json");
  if (!in) return false;
  const json m = json::parse(in, nullptr, false);
  return m.is_object() && m.value("completed", true);
}

// A point's hidden working directory, ".p0003.tmp-HOST.PID", renamed to p0003 when the point ends.
const std::string kTmpInfix = ".tmp-";

}  // namespace

SweepShard parse_shard(const std::string& text) {
  const auto bad = [&](const std::string& why) {
    return core::ConfigError("--shard '" + text + "': " + why + " (expected I/N with 0 <= I < N, e.g. --shard 0/4)");
  };
  const auto slash = text.find('/');
  if (slash == std::string::npos) throw bad("no '/'");
  const auto number = [&](const std::string& part, const char* what) {
    if (part.empty() || part.size() > 6 || part.find_first_not_of("0123456789") != std::string::npos) {
      throw bad(std::string(what) + " '" + part + "' is not a whole number");
    }
    return static_cast<std::size_t>(std::stoul(part));
  };
  SweepShard sh;
  sh.index = number(text.substr(0, slash), "index");
  sh.count = number(text.substr(slash + 1), "count");
  if (sh.count == 0) throw bad("the count must be at least 1");
  if (sh.count > 100000) throw bad("the count must be at most 100000");
  if (sh.index >= sh.count) throw bad("the index must be below the count (shards are numbered from 0)");
  return sh;
}

std::vector<std::string> shard_point_ids(const SweepPlan& plan, const SweepShard& sh) {
  std::vector<std::string> ids;
  for (const auto& pt : plan.points) {
    if (pt.index % sh.count == sh.index) ids.push_back(pt.id);
  }
  return ids;
}

MergeResult merge_sweep(const SweepRequest& req) {
  const SweepPlan plan = plan_sweep(req.sweep_path);
  if (!fs::is_directory(req.out_dir)) throw core::ConfigError("--out " + req.out_dir + ": no such sweep directory");
  record_sweep_file(req, true);
  MergeResult r;
  for (const auto& pt : plan.points) {
    const std::string pdir = req.out_dir + "/" + pt.id;
    if (is_done(pdir)) r.done.push_back(pt.id);
    else if (fs::exists(pdir + "/FAILED")) r.failed.push_back(pt.id);
    else r.missing.push_back(pt.id);
  }
  write_summary(plan, req.out_dir);
  if (!req.quiet) {
    std::printf("merge: %zu points: %zu done, %zu failed, %zu missing; %s/summary.csv\n", plan.points.size(),
                r.done.size(), r.failed.size(), r.missing.size(), req.out_dir.c_str());
    if (!r.missing.empty()) {
      std::printf("missing (not run or not finished; rerun their shards):");
      for (const auto& id : r.missing) std::printf(" %s", id.c_str());
      std::printf("\n");
    }
    for (const auto& id : r.failed) {
      std::ifstream f(req.out_dir + "/" + id + "/FAILED");
      std::string cause;
      std::getline(f, cause);
      std::printf("failed %s: %s\n", id.c_str(), cause.c_str());
    }
    std::fflush(stdout);
  }
  return r;
}

namespace {

// This process's points: all of them, or this shard's.
std::set<std::string> own_points(const SweepPlan& plan, const SweepRequest& req) {
  std::set<std::string> mine;
  for (const auto& pt : plan.points) {
    if (!req.shard || pt.index % req.shard->count == req.shard->index) mine.insert(pt.id);
  }
  return mine;
}

// Working directories left by a killed run of these points (this shard's only: other shards may
// be writing theirs right now).
void remove_stale_work_dirs(const std::string& out_dir, const std::set<std::string>& mine) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& e : fs::directory_iterator(out_dir, ec)) {
    const std::string n = e.path().filename().string();
    const auto infix = n.find(kTmpInfix);
    if (n.size() > 1 && n[0] == '.' && infix != std::string::npos && mine.count(n.substr(1, infix - 1))) {
      stale.push_back(e.path());
    }
  }
  for (const auto& p : stale) fs::remove_all(p, ec);  // not while iterating the directory
}

// Finished points are kept (counted in `already`); partial or failed ones (no metrics.json) are
// cleared and returned, to be redone.
std::vector<const SweepPoint*> points_to_run(const SweepPlan& plan, const std::string& out_dir,
                                             const std::set<std::string>& mine, std::size_t& already) {
  std::error_code ec;
  std::vector<const SweepPoint*> todo;
  for (const auto& pt : plan.points) {
    if (!mine.count(pt.id)) continue;
    const std::string pdir = out_dir + "/" + pt.id;
    if (is_done(pdir)) {
      ++already;
    } else {
      fs::remove_all(pdir, ec);
      todo.push_back(&pt);
    }
  }
  return todo;
}

// Runs one point in its working directory; the exit code and, when it threw, the cause.
int run_point(const SweepRequest& req, const SweepPlan& plan, const SweepPoint& pt, const std::string& work_dir,
              std::atomic<bool>& stop, std::string& cause) {
  RunRequest rr;
  rr.out_dir = work_dir;
  rr.is_virtual = !req.live;
  rr.quiet = true;
  rr.bin_dir = req.bin_dir;
  int rc = core::kExitFailed;
  try {
    setup::ConfigDraft cfgn = plan.base;
    for (const auto& o : plan.common_overrides) cfgn.apply_override(o);
    for (const auto& o : pt.overrides) cfgn.apply_override(o);
    cfgn.apply_override("experiment.session_id=" + std::to_string(((core::mono_ns() * 2654435761ull) ^ pt.index) % (1ull << 60) + 1));
    const setup::ExperimentConfig cfg = cfgn.parse();
    rc = run_experiment(rr, cfg, nullptr, &stop);
    if (rc == core::kExitFailed && is_done(rr.out_dir)) rc = core::kExitOk;  // ran to the end; unstable is a result
  } catch (const std::exception& e) {
    cause = e.what();
  }
  return rc;
}

// The points of one sweep process, run by a pool of workers, and its progress line.
class SweepRun {
 public:
  SweepRun(const SweepRequest& req, const SweepPlan& plan, std::vector<const SweepPoint*> todo, std::size_t already,
           std::size_t planned, std::atomic<bool>& stop)
      : req_(req), plan_(plan), todo_(std::move(todo)), already_(already), planned_(planned), stop_(stop),
        tty_(isatty(STDOUT_FILENO) && !req.quiet), t0_(core::mono_ns()),
        status_(planned, already, todo_.size(), tty_, stdout, req.status_every_s) {}

  // This thread keeps the status line (a TTY's rewritten line, or plain lines every --status-every)
  // while the workers run the points.
  void run(int workers) {
    std::vector<std::thread> pool;
    std::atomic<int> working{workers};
    for (int i = 0; i < workers; ++i) {
      pool.emplace_back([this, &working] {
        work();
        --working;
      });
    }
    while (working.load() > 0) {
      if (!req_.quiet) status_.update(elapsed_s(), counts());
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    for (auto& t : pool) t.join();
    if (!req_.quiet) {
      status_.update(elapsed_s(), counts(), /*force=*/true);  // the final count
      status_.finish();
    }
  }
  std::size_t done() const { return done_; }
  std::size_t failed() const { return failed_; }

 private:
  void work() {
    for (;;) {
      const SweepPoint* pt = nullptr;
      {
        std::lock_guard<std::mutex> lk(mu_);
        if (stop_.load() || next_ >= todo_.size()) return;
        pt = todo_[next_++];
        ++running_;
      }
      const std::string work_dir = req_.out_dir + "/." + pt->id + kTmpInfix + process_tag();
      std::string cause;
      const int rc = run_point(req_, plan_, *pt, work_dir, stop_, cause);
      std::lock_guard<std::mutex> lk(mu_);
      --running_;
      if (!finish_point(*pt, work_dir, rc, cause)) continue;
      ++done_;
      if (!req_.shard) write_summary(plan_, req_.out_dir);
      if (!req_.quiet && !tty_) progress(*pt, rc);
    }
  }

  // Records a failure and publishes the point's directory; false when the point was interrupted
  // (its partial directory is removed, to be redone next time). Called with mu_ held.
  bool finish_point(const SweepPoint& pt, const std::string& work_dir, int rc, const std::string& cause) {
    std::error_code ec;
    const std::string final_dir = req_.out_dir + "/" + pt.id;
    if (rc != core::kExitOk) {
      if (stop_.load() && !is_done(work_dir)) {
        fs::remove_all(work_dir, ec);  // interrupted (a live run's metrics say completed: false): redo next time
        return false;
      }
      ++failed_;
      fs::create_directories(work_dir, ec);
      if (!fs::exists(work_dir + "/FAILED")) core::write_file_atomic(work_dir + "/FAILED", (cause.empty() ? "run failed" : cause) + "\n");
      spdlog::warn("sweep point {} failed: {}", pt.id, cause.empty() ? "see " + final_dir + "/FAILED" : cause);
    }
    // Publish the whole point at once. A finished copy already there (a duplicate run of the
    // same shard) wins and ours goes; anything else there is a leftover and is replaced.
    if (is_done(final_dir)) {
      fs::remove_all(work_dir, ec);
    } else {
      fs::remove_all(final_dir, ec);
      fs::rename(work_dir, final_dir, ec);
      if (ec) {
        spdlog::error("sweep point {}: cannot rename {} to {}: {}", pt.id, work_dir, final_dir, ec.message());
        ++failed_;
      }
    }
    return true;
  }

  // The plain per-point line (not on a TTY, where the status line shows the counts). Called with mu_ held.
  void progress(const SweepPoint& pt, int rc) {
    const double el = elapsed_s();
    const double eta = el / static_cast<double>(done_) * static_cast<double>(todo_.size() - done_);
    std::printf("point %s %s (%zu/%zu), elapsed %.1f s, ETA %.1f s\n", pt.id.c_str(),
                rc == core::kExitOk ? "done" : "failed", done_ + already_, planned_, el, eta);
    std::fflush(stdout);
  }
  double elapsed_s() const { return core::ns_to_s(core::mono_ns() - t0_); }
  SweepCounts counts() {
    std::lock_guard<std::mutex> lk(mu_);
    return {done_, running_, failed_};
  }

  const SweepRequest& req_;
  const SweepPlan& plan_;
  const std::vector<const SweepPoint*> todo_;
  const std::size_t already_, planned_;
  std::atomic<bool>& stop_;
  const bool tty_;
  const std::int64_t t0_;
  SweepStatus status_;
  std::mutex mu_;
  std::size_t next_ = 0, done_ = 0, failed_ = 0, running_ = 0;
};

}  // namespace

int run_sweep(const SweepRequest& req, std::atomic<bool>* stop_in) {
  if (req.merge && req.shard) throw core::ConfigError("--merge and --shard: a merge reads every shard's points; give one of them");
  if (req.merge) {
    const MergeResult r = merge_sweep(req);
    return (r.failed.empty() && r.missing.empty()) ? core::kExitOk : core::kExitFailed;
  }
  SweepPlan plan = plan_sweep(req.sweep_path);
  std::error_code ec;
  fs::create_directories(req.out_dir, ec);
  if (ec) throw core::ConfigError("--out " + req.out_dir + ": cannot create directory: " + ec.message());
  const bool sharded = req.shard.has_value();
  record_sweep_file(req, sharded);
  std::atomic<bool>& stop = stop_in ? *stop_in : core::install_stop_signals();

  const std::set<std::string> mine = own_points(plan, req);
  remove_stale_work_dirs(req.out_dir, mine);
  std::size_t already = 0;
  std::vector<const SweepPoint*> todo = points_to_run(plan, req.out_dir, mine, already);
  const std::size_t planned = mine.size();
  if (!sharded) write_summary(plan, req.out_dir);
  const int jobs = req.jobs > 0 ? req.jobs : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int workers = req.live ? 1 : jobs;  // live points share the machine's clock: one at a time
  if (!req.quiet) {
    if (sharded) {
      std::printf("sweep shard %zu/%zu: %zu of %zu points (%zu already done, %zu to run), %d job(s), %s\n",
                  req.shard->index, req.shard->count, planned, plan.points.size(), already, todo.size(), workers,
                  req.live ? "live" : "virtual time");
    } else {
      std::printf("sweep: %zu points (%zu already done, %zu to run), %d job(s), %s\n", plan.points.size(), already,
                  todo.size(), workers, req.live ? "live" : "virtual time");
    }
    std::fflush(stdout);
  }

  SweepRun sweep(req, plan, std::move(todo), already, planned, stop);
  sweep.run(workers);
  if (!sharded) write_summary(plan, req.out_dir);
  if (stop.load()) {
    std::printf("sweep interrupted: %zu of %zu points finished; rerun the same command to resume\n",
                sweep.done() + already, planned);
    return core::kExitFailed;
  }
  if (!req.quiet) {
    if (sharded) {
      std::printf("sweep shard %zu/%zu done: %zu points, %zu failed; `--merge` writes %s/summary.csv\n",
                  req.shard->index, req.shard->count, planned, sweep.failed(), req.out_dir.c_str());
    } else {
      std::printf("sweep done: %zu points, %zu failed; %s/summary.csv\n", plan.points.size(), sweep.failed(),
                  req.out_dir.c_str());
    }
  }
  return sweep.failed() ? core::kExitFailed : core::kExitOk;
}

}  // namespace teleop::runner
