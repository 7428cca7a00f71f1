/// The lab tests `grainlab run` knows, by job.kind. Adding one: its file (protocols/<kind>_job.cpp, a LabTest and
/// its make function) and one line here (ARCHITECTURE.md, "Adding a lab test").
#include "protocols/driver.hpp"

namespace grainlab {

std::unique_ptr<LabTest> make_box_job(ConfigReader& cfg);
std::unique_ptr<LabTest> make_genesis_job(ConfigReader& cfg);
std::unique_ptr<LabTest> make_triaxial_job(ConfigReader& cfg);
std::unique_ptr<LabTest> make_oedometer_job(ConfigReader& cfg);
std::unique_ptr<LabTest> make_simple_shear_job(ConfigReader& cfg);

const std::vector<LabTestEntry>& lab_tests() {
  static const std::vector<LabTestEntry> tests{
      {"box", make_box_job},  // the default kind
      {"genesis", make_genesis_job},
      {"triaxial", make_triaxial_job},
      {"oedometer", make_oedometer_job},
      {"simple_shear", make_simple_shear_job},
  };
  return tests;
}

}  // namespace grainlab
