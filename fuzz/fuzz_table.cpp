// libFuzzer target: arbitrary bytes → the table parser. The parse either returns a table or
// throws InputError with a one-line message naming the file; a parsed table must then serve
// lookups (the table schedule, anywhere, including absurd operating points) without a crash
// or a non-finite entry. Anything else is a finding.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "fuzz_support.h"
#include "offline/scenario/input_error.h"
#include "offline/scenario/json_reader.h"
#include "offline/tables/table.h"
#include "offline/tables/table_schedule.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using almmpc::fuzz::Require;
  const std::string source = "fuzz-table.json";
  return almmpc::fuzz::ParseOrRefuse(data, size, source, [&](const std::string& text) {
    const almmpc::Table table = almmpc::ParseTable(almmpc::ParseJsonText(text, source), source);
    Require(table.shard || static_cast<int>(table.points.size()) == table.NumPoints(),
            "full table with missing points");
    // Round trip: what was accepted serialises and parses back to the same bytes (the parser
    // refusing the writer's output is a finding, not an InputError).
    const std::string bytes = almmpc::SerializeTable(table);
    std::string again;
    try {
      again = almmpc::SerializeTable(almmpc::ParseTable(nlohmann::json::parse(bytes), source));
    } catch (const almmpc::InputError& e) {
      Require(false, e.what());
    }
    Require(again == bytes, "table does not round-trip");
    if (table.shard) return;
    almmpc::TableSchedule schedule(table, std::nullopt, /*allow_uncertified=*/true);
    const double huge = 1e300, inf = std::numeric_limits<double>::infinity();
    const almmpc::OperatingPoint<double> ops[] = {
        table.GridPoint(0),
        table.GridPoint(table.NumPoints() - 1),
        {0.1, table.speed.min, table.steer.max},
        {-3.0, table.speed.max + 1, table.steer.min - 1},
        {huge, huge, -huge},
        {-huge, -huge, huge},
        {inf, 0.1, 0.0},
    };
    for (const auto& op : ops) {
      almmpc::ScheduleEntry<double> entry;
      const almmpc::ScheduleStatus status = schedule.Lookup(op, &entry);
      Require(status == almmpc::ScheduleStatus::kOk || status == almmpc::ScheduleStatus::kClamped ||
                  status == almmpc::ScheduleStatus::kUnavailable,
              "schedule status out of range");
      if (status != almmpc::ScheduleStatus::kUnavailable) {
        Require(entry.W.allFinite() && entry.K.allFinite() && std::isfinite(entry.max_eig), "non-finite entry");
        Require(entry.alpha_u > 0 && entry.alpha_u < 1, "alpha_u outside (0, 1)");
      }
    }
  });
}
