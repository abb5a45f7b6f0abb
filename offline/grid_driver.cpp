#include "offline/grid_driver.h"

#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "offline/input_error.h"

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
struct alignas(PointRecord) SharedBlock {
  std::atomic<int> points_done;
};
static_assert(sizeof(SharedBlock) % alignof(PointRecord) == 0, "PointRecord after SharedBlock would be misaligned");

void SolveChunk(const Table& table, const LmiOptions& options, int chunk, BarrierSolver& solver, PointRecord* records,
                const std::vector<int>& slot_of_index, SharedBlock* shared) {
  std::optional<LmiVariables> previous;
  double previous_phi = 0;
  for (int index : ChunkPoints(table, chunk)) {
    const OperatingPoint<double> op = table.GridPoint(index);
    const LmiProblem problem = AssembleLmi(table.lmi, op);
    std::optional<LmiVariables> warm;
    if (previous) warm = RotateLmiVariables(*previous, op.heading_rad - previous_phi);
    const LmiSolution s = SolveLmi(problem, options, solver, warm ? &*warm : nullptr);
    PointRecord& r = records[slot_of_index[static_cast<std::size_t>(index)]];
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
    shared->points_done.fetch_add(1);
  }
}

void ShowProgress(int done, int total) {
  const int width = 40;
  const int filled = total > 0 ? width * done / total : width;
  std::fprintf(stderr, "\r[%.*s%*s] %d/%d points", filled, "########################################", width - filled,
               "", done, total);
  std::fflush(stderr);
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

Table SolveGrid(const Scenario& scenario, const GridOptions& options) {
  if (options.heading != HeadingChoice::kReduced && (options.phi_points < 2 || options.phi_points > 100000)) {
    throw InputError("phi-points: " + std::to_string(options.phi_points) + " is out of range [2, 100000]");
  }
  if (options.threads < 1 || options.threads > 256) {
    throw InputError("threads: " + std::to_string(options.threads) + " is out of range [1, 256]");
  }
  Table table = MakeTableSkeleton(scenario, options.phi_points, options.heading);
  int shard_index = 0, shard_count = 1;
  if (options.shard) {
    shard_index = options.shard->first;
    shard_count = options.shard->second;
    if (shard_count < 1 || shard_index < 0 || shard_index >= shard_count) {
      throw InputError("shard: " + std::to_string(shard_index) + "/" + std::to_string(shard_count) +
                       " is out of range (need 0 <= i < n)");
    }
    table.shard = options.shard;
  }
  std::vector<int> chunks;
  for (int c = 0; c < table.NumChunks(); ++c)
    if (c % shard_count == shard_index) chunks.push_back(c);
  std::vector<int> indices;
  for (int c : chunks)
    for (int i : ChunkPoints(table, c)) indices.push_back(i);
  std::sort(indices.begin(), indices.end());
  std::vector<int> slot_of_index(static_cast<std::size_t>(table.NumPoints()), -1);
  for (std::size_t s = 0; s < indices.size(); ++s)
    slot_of_index[static_cast<std::size_t>(indices[s])] = static_cast<int>(s);

  LmiOptions lmi_options;
  lmi_options.objective = scenario.lmi.objective;
  lmi_options.margin = scenario.lmi.margin;

  const std::size_t bytes = sizeof(SharedBlock) + sizeof(PointRecord) * std::max<std::size_t>(indices.size(), 1);
  void* memory = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (memory == MAP_FAILED) throw std::runtime_error("grid: cannot map shared memory");
  std::memset(memory, 0, bytes);
  auto* shared = new (memory) SharedBlock{};
  auto* records = reinterpret_cast<PointRecord*>(static_cast<char*>(memory) + sizeof(SharedBlock));
  const int total = static_cast<int>(indices.size());
  const int workers = std::min<int>(options.threads, std::max<int>(1, static_cast<int>(chunks.size())));

  std::string failure;
  if (workers == 1) {
    BarrierSolver solver;
    for (int c : chunks) {
      SolveChunk(table, lmi_options, c, solver, records, slot_of_index, shared);
      if (options.show_progress) ShowProgress(shared->points_done.load(), total);
    }
  } else {
    std::fflush(nullptr);
    std::vector<pid_t> children;
    for (int w = 0; w < workers; ++w) {
      const pid_t pid = ::fork();
      if (pid < 0) {
        failure = "grid: fork failed";
        break;
      }
      if (pid == 0) {
        int code = 0;
        try {
          BarrierSolver solver;
          for (std::size_t k = static_cast<std::size_t>(w); k < chunks.size(); k += static_cast<std::size_t>(workers)) {
            SolveChunk(table, lmi_options, chunks[k], solver, records, slot_of_index, shared);
          }
        } catch (...) {
          code = 1;
        }
        ::_exit(code);
      }
      children.push_back(pid);
    }
    int running = static_cast<int>(children.size());
    while (running > 0) {
      int status = 0;
      const pid_t pid = ::waitpid(-1, &status, options.show_progress ? WNOHANG : 0);
      if (pid > 0) {
        --running;
        if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) failure = "grid: a worker process failed";
      } else if (pid == 0) {
        ShowProgress(shared->points_done.load(), total);
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      } else if (errno != EINTR) {
        break;
      }
    }
  }
  if (options.show_progress) {
    ShowProgress(shared->points_done.load(), total);
    std::fprintf(stderr, "\n");
  }
  for (int s = 0; s < total && failure.empty(); ++s) {
    const PointRecord& r = records[s];
    if (!r.done) {
      failure = "grid: point " + std::to_string(indices[static_cast<std::size_t>(s)]) + " was not solved";
      break;
    }
    TablePoint p;
    p.index = indices[static_cast<std::size_t>(s)];
    p.op = table.GridPoint(p.index);
    p.status = static_cast<LmiStatus>(r.status);
    Eigen::VectorXd x(kTableValues);
    for (int k = 0; k < kTableValues; ++k) x[k] = r.x[k];
    p.variables = UnpackLmiVariables(x, Multiplier::kScalar);
    p.max_eig = r.max_eig;
    p.iterations = r.iterations;
    table.points.push_back(p);
  }
  ::munmap(memory, bytes);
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
