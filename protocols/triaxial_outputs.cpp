#include "protocols/triaxial_outputs.hpp"

namespace grainlab {

TriaxialOutputReport write_triaxial_outputs(const std::string& /*dir*/, const Simulation& /*sim*/,
                                            const std::vector<TriaxialRecord>& records,
                                            const TriaxialSummary& /*summary*/,
                                            const std::vector<MeasuredCurve>& measured,
                                            const TriaxialOutputOptions& /*options*/,
                                            const std::string& /*manifest_json*/) {
  TriaxialOutputReport report;
  std::vector<double> ea, q, ev;
  for (const TriaxialRecord& r : records) ea.push_back(r.eps_a), q.push_back(r.q), ev.push_back(r.eps_v);
  for (const MeasuredCurve& m : measured) report.misfits.push_back(curve_misfit(ea, q, ev, m));
  return report;
}

}  // namespace grainlab
