// The table-file schedule at absurd operating points: clamped to the table's edge, never an
// index outside it (a fuzzing regression: a speed of 1e300 was converted to int unclamped).
#include "offline/tables/table_schedule.h"

#include <limits>

#include <catch2/catch.hpp>

#include "offline/scenario/json_reader.h"
#include "test_paths.h"

namespace almmpc {

TEST_CASE("table schedule lookups far outside the grid are clamped", "[table][validation]") {
  // A figure-eight table on a 2 × 2 × 2 grid (the fuzzers' seed), with a certificate attached
  // so that the lookup reads the per-cell margin.
  const std::string path = test::SourcePath("fuzz/corpus/fuzz_table/figure-eight-2x2x2.json");
  Table table = ParseTable(ParseJsonText(ReadInputFile(path, "table"), path), path);
  REQUIRE(table.speed.points == 2);
  REQUIRE(table.steer.points == 2);
  TableCertification certificate;
  certificate.certified = true;
  certificate.worst_max_eig = -1e-3;
  certificate.cell_max_eig.assign(static_cast<std::size_t>(table.NumCells()), -1e-3);
  table.certification = certificate;
  TableSchedule schedule(table);
  const double huge = 1e300;
  for (const OperatingPoint<double>& op :
       {OperatingPoint<double>{0.5, huge, 0.0}, OperatingPoint<double>{0.5, -huge, huge},
        OperatingPoint<double>{-huge, 0.15, -huge},
        OperatingPoint<double>{0.5, std::numeric_limits<double>::max(), 0.0}}) {
    INFO("phi " << op.heading_rad << " speed " << op.speed_mps << " steer " << op.steer_rad);
    ScheduleEntry<double> entry;
    const ScheduleStatus status = schedule.Lookup(op, &entry);
    CHECK(status == ScheduleStatus::kClamped);  // every point is feasible: the edge's entry
    CHECK(entry.max_eig == -1e-3);
    CHECK(entry.W.allFinite());
  }
}

}  // namespace almmpc
