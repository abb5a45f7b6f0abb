#include "offline/tables/grid_driver.h"

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>

#include "offline/scenario/input_error.h"

namespace almmpc {
namespace {

// One solved point as written by a worker process into shared memory.
struct PointRecord {
  std::int32_t done;
  std::int32_t status;
  std::int32_t iterations;
  double x[kTableValues];
  double max_eig;
};

// The records follow the block in the same mapping: the block's size must keep them aligned.
// `failure` holds the first failing worker's message: who wins `failed` writes it, then sets
// `written`, so that the parent never reads a message another worker is still copying.
struct alignas(PointRecord) SharedBlock {
  std::atomic<int> points_done;
  std::atomic<int> failed;
  std::atomic<int> written;
  char failure[476];
};
static_assert(sizeof(SharedBlock) % alignof(PointRecord) == 0, "PointRecord after SharedBlock would be misaligned");

// What every chunk of one grid run shares: the table, the LMI options and where each point's
// record goes.
struct GridJob {
  const Table& table;
  LmiOptions lmi;
  std::function<void(int)> before_point;
  std::vector<int> chunks;         ///< the shard's chunks
  std::vector<int> indices;        ///< the shard's point indices, ascending
  std::vector<int> slot_of_index;  ///< point index → record slot (−1: not in the shard)
};

// The shared memory of a grid run (a SharedBlock, then one PointRecord per slot), zeroed, and
// unmapped on every path out, an exception included.
class SharedRecords {
 public:
  explicit SharedRecords(std::size_t count)
      : bytes_(sizeof(SharedBlock) + sizeof(PointRecord) * std::max<std::size_t>(count, 1)) {
    memory_ = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    if (memory_ == MAP_FAILED) throw std::runtime_error("grid: cannot map shared memory");
    std::memset(memory_, 0, bytes_);
    block_ = new (memory_) SharedBlock{};
    records_ = reinterpret_cast<PointRecord*>(static_cast<char*>(memory_) + sizeof(SharedBlock));
  }
  ~SharedRecords() { ::munmap(memory_, bytes_); }
  SharedRecords(const SharedRecords&) = delete;
  SharedRecords& operator=(const SharedRecords&) = delete;
  SharedBlock* block() const { return block_; }
  PointRecord* records() const { return records_; }

 private:
  std::size_t bytes_;
  void* memory_ = nullptr;
  SharedBlock* block_ = nullptr;
  PointRecord* records_ = nullptr;
};

void SolveChunk(const GridJob& job, int chunk, BarrierSolver& solver, const SharedRecords& memory) {
  std::optional<LmiVariables> previous;
  double previous_phi = 0;
  for (int index : ChunkPoints(job.table, chunk)) {
    if (job.before_point) job.before_point(index);
    const OperatingPoint<double> op = job.table.GridPoint(index);
    const LmiProblem problem = AssembleLmi(job.table.lmi, op);
    std::optional<LmiVariables> warm;
    if (previous) warm = RotateLmiVariables(*previous, op.heading_rad - previous_phi);
    const LmiSolution s = SolveLmi(problem, job.lmi, solver, warm ? &*warm : nullptr);
    PointRecord& r = memory.records()[job.slot_of_index[static_cast<std::size_t>(index)]];
    r.status = static_cast<std::int32_t>(s.status);
    r.iterations = s.iterations;
    const Eigen::VectorXd x = PackLmiVariables(s.variables, Multiplier::kScalar);
    for (int k = 0; k < kTableValues; ++k) r.x[k] = x[k];
    r.max_eig = s.max_eig;
    r.done = 1;
    if (s.status == LmiStatus::kFeasible) {
      previous = s.variables;
      previous_phi = op.heading_rad;
    }
    memory.block()->points_done.fetch_add(1);
  }
}

// Keeps the first failure's message in shared memory for the parent (truncated to fit).
void RecordFailure(const SharedRecords& memory, const std::string& message) {
  SharedBlock& b = *memory.block();
  int expected = 0;
  if (!b.failed.compare_exchange_strong(expected, 1)) return;
  const std::size_t n = std::min(message.size(), sizeof b.failure - 1);
  std::memcpy(b.failure, message.data(), n);
  b.failure[n] = '\0';
  b.written.store(1, std::memory_order_release);
}

void ShowProgress(int done, int total) {
  const int width = 40;
  const int filled = total > 0 ? width * done / total : width;
  std::fprintf(stderr, "\r[%.*s%*s] %d/%d points", filled, "########################################", width - filled,
               "", done, total);
  std::fflush(stderr);
}

void CheckGridOptions(const GridOptions& options) {
  if (options.heading != HeadingChoice::kReduced && (options.phi_points < 2 || options.phi_points > kMaxGridPoints)) {
    throw InputError("phi-points: " + std::to_string(options.phi_points) + " is out of range [2, " +
                     std::to_string(kMaxGridPoints) + "]");
  }
  if (options.threads < 1 || options.threads > kMaxGridThreads) {
    throw InputError("threads: " + std::to_string(options.threads) + " is out of range [1, " +
                     std::to_string(kMaxGridThreads) + "]");
  }
}

// The shard's chunks and points (all of them without a shard); sets table->shard.
GridJob PlanShard(Table* table, const Scenario& scenario, const GridOptions& options) {
  int shard_index = 0, shard_count = 1;
  if (options.shard) {
    shard_index = options.shard->first;
    shard_count = options.shard->second;
    if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) {
      throw InputError("shard: " + std::to_string(shard_index) + "/" + std::to_string(shard_count) +
                       " is out of range (need 0 <= i < n)");
    }
    table->shard = options.shard;
  }
  GridJob job{*table, LmiOptions{}, options.before_point, {}, {}, {}};
  job.lmi.objective = scenario.lmi.objective;
  job.lmi.margin = scenario.lmi.margin;
  for (int c = 0; c < table->NumChunks(); ++c)
    if (c % shard_count == shard_index) job.chunks.push_back(c);
  for (int c : job.chunks)
    for (int i : ChunkPoints(*table, c)) job.indices.push_back(i);
  std::sort(job.indices.begin(), job.indices.end());
  job.slot_of_index.assign(static_cast<std::size_t>(table->NumPoints()), -1);
  for (std::size_t s = 0; s < job.indices.size(); ++s)
    job.slot_of_index[static_cast<std::size_t>(job.indices[s])] = static_cast<int>(s);
  return job;
}

// Waits for every worker, drawing the progress bar meanwhile when asked; returns a failure or "".
std::string WaitForWorkers(int running, const SharedRecords& memory, int total, bool show_progress) {
  std::string failure;
  while (running > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, show_progress ? WNOHANG : 0);
    if (pid > 0) {
      --running;
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        // The worker's own message when it wrote one; a signal or an exit without one otherwise.
        const SharedBlock& b = *memory.block();
        if (b.written.load(std::memory_order_acquire) != 0) {
          failure = std::string(b.failure, ::strnlen(b.failure, sizeof b.failure));
        } else if (failure.empty()) {
          failure = WIFSIGNALED(status)
                        ? "grid: a worker process was killed by signal " + std::to_string(WTERMSIG(status))
                        : "grid: a worker process exited with status " +
                              std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1);
        }
      }
    } else if (pid == 0) {
      ShowProgress(memory.block()->points_done.load(), total);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    } else if (errno != EINTR) {
      break;
    }
  }
  return failure;
}

// Solves the job's chunks in `workers` forked processes (chunk k goes to worker k mod workers);
// returns a failure or "".
std::string SolveInWorkers(const GridJob& job, int workers, const SharedRecords& memory, bool show_progress) {
  std::fflush(nullptr);
  std::string failure;
  int children = 0;
  for (int w = 0; w < workers; ++w) {
    const pid_t pid = ::fork();
    if (pid < 0) {
      failure = "grid: fork failed";
      break;
    }
    if (pid == 0) {
      int code = 0;
      std::string message;
      try {
        BarrierSolver solver;
        for (std::size_t k = static_cast<std::size_t>(w); k < job.chunks.size(); k += static_cast<std::size_t>(workers))
          SolveChunk(job, job.chunks[k], solver, memory);
      } catch (const std::exception& e) {
        code = 1;
        message = e.what();
      } catch (...) {
        code = 1;
        message = "an exception that is not a std::exception";
      }
      if (code != 0) RecordFailure(memory, "grid: worker " + std::to_string(w) + " failed: " + message);
      ::_exit(code);
    }
    ++children;
  }
  const std::string waited = WaitForWorkers(children, memory, static_cast<int>(job.indices.size()), show_progress);
  return failure.empty() ? waited : failure;
}

// Appends the solved records to the table's points, in index order; returns a failure or "".
std::string CollectPoints(const GridJob& job, const SharedRecords& memory, Table* table) {
  for (std::size_t s = 0; s < job.indices.size(); ++s) {
    const PointRecord& r = memory.records()[s];
    if (!r.done) return "grid: point " + std::to_string(job.indices[s]) + " was not solved";
    TablePoint p;
    p.index = job.indices[s];
    p.op = table->GridPoint(p.index);
    p.status = static_cast<LmiStatus>(r.status);
    p.variables = UnpackLmiVariables(Eigen::Map<const Eigen::VectorXd>(r.x, kTableValues), Multiplier::kScalar);
    p.max_eig = r.max_eig;
    p.iterations = r.iterations;
    table->points.push_back(p);
  }
  return "";
}

}  // namespace

std::vector<int> ChunkPoints(const Table& table, int chunk) {
  const int per_row = (table.phi_points + kTableChunkSize - 1) / kTableChunkSize;
  const int row = chunk / per_row;
  const int first = (chunk % per_row) * kTableChunkSize;
  const int last = std::min(first + kTableChunkSize, table.phi_points);
  std::vector<int> out;
  for (int i = first; i < last; ++i) out.push_back(row * table.phi_points + i);
  return out;
}

GridOptions GridOptionsFor(const Scenario& scenario) {
  GridOptions options;
  options.phi_points = scenario.grid.phi_points;
  options.heading = scenario.grid.heading;
  return options;
}

Table SolveGrid(const Scenario& scenario, const GridOptions& options) {
  CheckGridOptions(options);
  Table table = MakeTableSkeleton(scenario, options.phi_points, options.heading);
  const GridJob job = PlanShard(&table, scenario, options);
  const SharedRecords memory(job.indices.size());
  const int total = static_cast<int>(job.indices.size());
  const int workers = std::min<int>(options.threads, std::max<int>(1, static_cast<int>(job.chunks.size())));
  std::string failure;
  if (workers == 1) {
    BarrierSolver solver;
    for (int c : job.chunks) {
      SolveChunk(job, c, solver, memory);
      if (options.show_progress) ShowProgress(memory.block()->points_done.load(), total);
    }
  } else {
    failure = SolveInWorkers(job, workers, memory, options.show_progress);
  }
  if (options.show_progress) {
    ShowProgress(memory.block()->points_done.load(), total);
    std::fprintf(stderr, "\n");
  }
  if (failure.empty()) failure = CollectPoints(job, memory, &table);
  if (!failure.empty()) throw std::runtime_error(failure);
  return table;
}

Table MergeTables(const std::vector<Table>& shards, const std::vector<std::string>& sources) {
  if (shards.empty()) throw InputError("merge: no shard files given");
  Table merged = shards.front();
  merged.shard.reset();
  merged.certification.reset();
  merged.points.clear();
  std::vector<const TablePoint*> by_index(static_cast<std::size_t>(merged.NumPoints()), nullptr);
  for (std::size_t s = 0; s < shards.size(); ++s) {
    const Table& t = shards[s];
    const std::string& src = sources[s];
    if (t.scenario_hash != merged.scenario_hash) throw InputError(src + ": scenario.hash differs from " + sources[0]);
    if (t.heading != merged.heading || t.phi_points != merged.phi_points || t.speed.points != merged.speed.points ||
        t.steer.points != merged.steer.points || t.speed.min != merged.speed.min || t.speed.max != merged.speed.max ||
        t.steer.min != merged.steer.min || t.steer.max != merged.steer.max) {
      throw InputError(src + ": grid differs from " + sources[0]);
    }
    for (const TablePoint& p : t.points) {
      auto& slot = by_index[static_cast<std::size_t>(p.index)];
      if (slot) throw InputError(src + ": point " + std::to_string(p.index) + " appears in more than one shard");
      slot = &p;
    }
  }
  for (std::size_t i = 0; i < by_index.size(); ++i) {
    if (!by_index[i]) throw InputError("merge: point " + std::to_string(i) + " is missing from every shard");
    merged.points.push_back(*by_index[i]);
  }
  return merged;
}

}  // namespace almmpc
