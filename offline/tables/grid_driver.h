// almmpc — solving LMI (19) on every point of a table's grid, in parallel processes, by shard.
#pragma once

#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "offline/scenario/scenario.h"
#include "offline/tables/table.h"

namespace almmpc {

/// Worker processes of one grid run at most (--threads).
inline constexpr int kMaxGridThreads = 256;

struct GridOptions {
  /// kAuto: the reduced form (heading 0 only) when Q1 commutes with the heading rotation,
  /// else gridded; kGridded keeps the φ grid on request (to compare the forms).
  HeadingChoice heading = HeadingChoice::kAuto;
  int phi_points = 72;  ///< gridded form only, in [2, kMaxGridPoints] (offline/scenario/scenario.h)
  /// Worker processes. Ipopt with MUMPS is not thread-safe, so parallelism uses fork():
  /// each worker owns its own Ipopt instance and writes into shared memory.
  int threads = 1;
  std::optional<std::pair<int, int>> shard;  ///< (i, n): solve only chunks c with c mod n = i.
  bool show_progress = false;                ///< a progress bar on stderr.
  /// Called before each point is solved, with its index, in the process that solves it (a
  /// worker, or the caller with one thread). An exception it throws fails the grid with its
  /// message (the tests use it to make a worker fail); empty: nothing is called.
  std::function<void(int point_index)> before_point;
};

/// The scenario's own grid choice (grid.phi_points, grid.heading); every other option at its default.
GridOptions GridOptionsFor(const Scenario& scenario);

/// Solves every grid point (of the shard) and returns the table, points in index order.
/// Throws InputError on invalid options; a failed worker process is an std::runtime_error
/// naming the worker and carrying its exception's message.
Table SolveGrid(const Scenario& scenario, const GridOptions& options);

/// Combines shard tables into the full table: same scenario and grid, every point exactly
/// once. The result serialises to exactly the bytes of the unsharded run.
Table MergeTables(const std::vector<Table>& shards, const std::vector<std::string>& sources);

/// Indices of the grid points of chunk c.
std::vector<int> ChunkPoints(const Table& table, int chunk);

}  // namespace almmpc
