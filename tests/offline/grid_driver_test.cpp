// The grid driver: chunks partition the grid, and shards merged give the unsharded bytes.
#include "offline/tables/grid_driver.h"

#include <set>
#include <stdexcept>
#include <vector>

#include <catch2/catch.hpp>

#include "offline/scenario/input_error.h"
#include "test_paths.h"

namespace almmpc {

TEST_CASE("grid driver: the chunks cover every grid point exactly once", "[grid]") {
  // Example 2 has speed and steering axes: chunks run along φ within each (v_d, δ_d) row, and
  // 20 headings give rows of two full chunks and a short one.
  for (const std::string& config : {test::Example1(), test::Example2()}) {
    INFO(config);
    const Table table = MakeTableSkeleton(LoadScenario(config), 20);
    std::vector<int> seen(static_cast<std::size_t>(table.NumPoints()), 0);
    for (int c = 0; c < table.NumChunks(); ++c) {
      const std::vector<int> points = ChunkPoints(table, c);
      REQUIRE_FALSE(points.empty());
      CHECK(points.size() <= static_cast<std::size_t>(kTableChunkSize));
      for (std::size_t k = 0; k < points.size(); ++k) {
        REQUIRE(points[k] >= 0);
        REQUIRE(points[k] < table.NumPoints());
        ++seen[static_cast<std::size_t>(points[k])];
        // Consecutive headings of one row: the warm start runs along φ.
        if (k > 0) CHECK(points[k] == points[k - 1] + 1);
      }
      CHECK(points.front() / table.phi_points == points.back() / table.phi_points);
    }
    CHECK(std::set<int>(seen.begin(), seen.end()) == std::set<int>{1});
  }
}

TEST_CASE("grid driver: shards 0/2 and 1/2 merged serialise to the unsharded table's bytes", "[grid][ipopt]") {
  const Scenario s = LoadScenario(test::Example1());
  GridOptions o;
  o.heading = HeadingChoice::kGridded;  // the φ chunks are what is sharded here
  o.phi_points = 20;                    // chunks of 8, 8 and 4 headings: shard 0 gets two, shard 1 one
  const Table whole = SolveGrid(s, o);
  REQUIRE(whole.points.size() == 20u);
  o.threads = 2;  // the number of workers does not matter either
  o.shard = std::pair{0, 2};
  const Table s0 = SolveGrid(s, o);
  o.shard = std::pair{1, 2};
  const Table s1 = SolveGrid(s, o);
  CHECK(s0.points.size() == 12u);
  CHECK(s1.points.size() == 8u);
  CHECK(s0.shard == std::pair{0, 2});
  const Table merged = MergeTables({s1, s0}, {"s1.json", "s0.json"});
  CHECK_FALSE(merged.shard.has_value());
  CHECK(SerializeTable(merged) == SerializeTable(whole));
  // A shard given twice, or one missing, is refused.
  CHECK_THROWS_WITH(MergeTables({s0, s0}, {"a.json", "b.json"}), Catch::Contains("appears in more than one shard"));
  CHECK_THROWS_WITH(MergeTables({s0}, {"a.json"}), Catch::Contains("is missing from every shard"));
  o.shard = std::pair{2, 2};
  CHECK_THROWS_AS(SolveGrid(s, o), InputError);
}

TEST_CASE("grid driver: a failing point's message reaches the caller, from a worker as from one thread", "[grid]") {
  const Scenario s = LoadScenario(test::Example1());
  GridOptions o;
  o.heading = HeadingChoice::kGridded;
  o.phi_points = 20;  // three chunks: two workers each get one or two
  o.before_point = [](int index) {
    if (index == 13) throw std::runtime_error("point 13 refused by the test");
  };
  for (int threads : {1, 2}) {
    INFO(threads << " thread(s)");
    o.threads = threads;
    CHECK_THROWS_WITH(SolveGrid(s, o), Catch::Contains("point 13 refused by the test"));
  }
  // With two workers the message names the worker (point 13 is in chunk 1, which worker 1 solves).
  o.threads = 2;
  CHECK_THROWS_WITH(SolveGrid(s, o), Catch::Contains("grid: worker 1 failed: point 13 refused by the test"));
}

}  // namespace almmpc
