// iss_consumer SCENE: reads an iss-scene/1 file, finds its shape with the newton back-end and prints
// each stage's status and energies. Exit code 0 when every stage converged by the verdict.
#include <cstdio>
#include <exception>

#include <iss/pipeline.hpp>
#include <iss/scene.hpp>
#include <iss/solvers/registry.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: iss_consumer SCENE\n");
    return 2;
  }
  try {
    const iss::Scene scene = iss::read_scene_file(argv[1]);
    const iss::SolverInfo* newton = iss::find_solver("newton");
    if (newton == nullptr) {
      std::fprintf(stderr, "iss_consumer: the installed iss has no newton back-end\n");
      return 2;
    }
    iss::PipelineOptions options;
    options.frame = iss::auto_frame(newton->needs_hessian, scene);
    const iss::PipelineResult result = iss::run_pipeline(scene, newton->name, newton->solve, options);
    for (const auto& stage : result.stages)
      std::printf("%-10s %-10s bending %.10g J  twisting %.10g J  total %.10g J\n", iss::to_string(stage.kind),
                  iss::to_string(stage.status), stage.energy.bending, stage.energy.twisting, stage.energy.total());
    return result.all_converged() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "iss_consumer: %s\n", e.what());
    return 2;
  }
}
