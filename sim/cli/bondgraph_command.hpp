#pragma once
// `twomr-sim bondgraph run GRAPH.json [--inputs INPUTS.json] --duration T [--sample-dt DT]
// [--out RESULT.json]` (docs/bondgraph-format.md "Running a graph"): any bond graph in the exchange
// format, run without the server, with the result bondgraph.simulate answers with.
#include <string>
#include <vector>

namespace twomr::cli {

extern const char* const kBondGraphUsage;
// args: what follows "bondgraph" on the command line. Returns the exit status: 0 done, 1 the run
// failed (solver failure, output not writable), 2 bad command line or bad file (the message names
// the flag, or the file and the field).
int bondgraph_main(const std::vector<std::string>& args);

}  // namespace twomr::cli
