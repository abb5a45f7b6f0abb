// The table half of the bench/m4 image: the generated float table as the controller's schedule.
// Compiled once per table; m4_step.cpp (the controller) once per optimisation level.
//
//   ALMMPC_TABLE, ALMMPC_TABLE_HEADER  the generated float table (almmpc codegen --scalar float)
//   ALMMPC_M4_EXAMPLE                  1 (Example 1's circle, default) or 2 (Example 2's figure-eight)
//   ALMMPC_M4_CLOSED_LOOP_STEPS, ALMMPC_M4_RANDOM_STEPS  how many states of each kind
#include "online/generated_schedule.h"
#include ALMMPC_TABLE_HEADER

#ifndef ALMMPC_M4_EXAMPLE
#define ALMMPC_M4_EXAMPLE 1
#endif

static_assert(sizeof(ALMMPC_TABLE::Scalar) == 4, "bench/m4 measures a float table");

almmpc::Schedule<float>& M4Schedule() {
  static almmpc::GeneratedSchedule<ALMMPC_TABLE> schedule;
  return schedule;
}

int M4Example() { return ALMMPC_M4_EXAMPLE; }

// How many states to step (here, so that m4_step.cpp compiles once per level whatever the counts).
int M4ClosedLoopSteps() { return ALMMPC_M4_CLOSED_LOOP_STEPS; }
int M4RandomSteps() { return ALMMPC_M4_RANDOM_STEPS; }
