// iss._iss: the native half of the Python package (docs/python.md). Thin: every number comes from
// the same iss::core and iss::solvers functions the CLI calls; this file only converts between
// them and Python. The public, documented API is the pure-Python package python/iss/.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/map.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <limits>
#include <optional>

#include "iss/check.hpp"
#include "iss/output_file.hpp"
#include "iss/result_io.hpp"
#include "iss/scene.hpp"
#include "iss/solvers/registry.hpp"
#include "iss/stability.hpp"
#include "iss/stage_cache.hpp"
#include "internal_forces.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using Array = nb::ndarray<nb::numpy, double>;

// A dict from key, value, key, value, ...
inline void put(nb::dict&) {}
template <class V, class... Rest>
void put(nb::dict& d, const char* key, V&& value, Rest&&... rest) {
  d[key] = std::forward<V>(value);
  put(d, std::forward<Rest>(rest)...);
}
template <class... A>
nb::dict make_dict(A&&... args) {
  nb::dict d;
  put(d, std::forward<A>(args)...);
  return d;
}

// A NumPy array that owns a copy of `values`, shaped (rows, cols) (cols 0: one-dimensional).
Array make_array(std::vector<double> values, size_t rows, size_t cols) {
  auto* owned = new std::vector<double>(std::move(values));
  nb::capsule owner(owned, [](void* p) noexcept { delete static_cast<std::vector<double>*>(p); });
  if (cols == 0) return Array(owned->data(), {rows}, owner);
  return Array(owned->data(), {rows, cols}, owner);
}

Array vec3_array(const std::vector<iss::Vec3>& v) {
  std::vector<double> flat;
  flat.reserve(3 * v.size());
  for (const auto& p : v) flat.insert(flat.end(), {p.x(), p.y(), p.z()});
  return make_array(std::move(flat), v.size(), 3);
}

// The scene as an iss-scene/1 document with every field explicit (no "defaults"): the form the
// Python Scene edits and hands back to parse_scene, so a round trip is exact.
nlohmann::json scene_to_json(const iss::Scene& sc) {
  using nlohmann::json;
  json strands = json::array(), crossings = json::array();
  auto vec = [](const iss::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  for (const auto& s : sc.strands) {
    const auto& m = s.material;
    strands.push_back({{"id", s.id},
                       {"start", vec(s.start)},
                       {"end", vec(s.end)},
                       {"length", s.length},
                       {"edges", s.edges},
                       {"twist_start_deg", s.twist_start_deg},
                       {"twist_end_deg", s.twist_end_deg},
                       {"clamp", iss::to_string(s.clamp)},
                       {"material",
                        {{"E", m.youngs_modulus},
                         {"nu", m.poisson_ratio},
                         {"width", m.width},
                         {"thickness", m.thickness},
                         {"torsion", iss::to_string(m.torsion)}}}});
  }
  for (const auto& c : sc.crossings) {
    std::string order;
    for (const auto& id : c.order) order += (order.empty() ? "" : ">") + id;
    crossings.push_back({{"handle", vec(c.handle)}, {"order", order}, {"offset", c.offset},
                         {"crossing_point", iss::to_string(c.point)}});
  }
  return {{"format", "iss-scene/1"}, {"name", sc.name}, {"strands", strands}, {"crossings", crossings}};
}

[[noreturn]] void bad_option(const std::string& key, const std::string& why) {
  throw nb::value_error(("iss.solve: option '" + key + "': " + why).c_str());
}

// What `iss solve` would be given: its defaults (cli/main.cpp, SolveCommand) and the options it
// understands, by the same names without the dashes; anything else is a back-end option
// (`--option KEY=VALUE`), which the back-end refuses if it does not know it.
struct SolveRequest {
  iss::PipelineOptions po;
  std::string frame = "auto";
  int nested = 0;
};

SolveRequest read_options(const std::map<std::string, nb::object>& options) {
  SolveRequest rq;
  auto& so = rq.po.solver;
  auto& vt = rq.po.verdict;
  so.constraint_tolerance = vt.feasibility;
  so.max_iterations = 20000;
  so.time_limit_s = 60.0;
  auto number = [](const std::string& key, const nb::object& v) {
    if (!nb::isinstance<nb::float_>(v) && !nb::isinstance<nb::int_>(v)) bad_option(key, "expected a number");
    return nb::cast<double>(v);
  };
  auto integer = [](const std::string& key, const nb::object& v) {
    if (!nb::isinstance<nb::int_>(v) || nb::isinstance<nb::bool_>(v)) bad_option(key, "expected an integer");
    return nb::cast<long long>(v);
  };
  auto word = [](const std::string& key, const nb::object& v) {
    if (!nb::isinstance<nb::str>(v)) bad_option(key, "expected a string");
    return nb::cast<std::string>(v);
  };
  for (const auto& [key, v] : options) {
    if (key == "tol") so.tolerance = number(key, v);
    else if (key == "constraint_tol") so.constraint_tolerance = number(key, v);
    else if (key == "max_iter") so.max_iterations = static_cast<int>(integer(key, v));
    else if (key == "time_limit") so.time_limit_s = number(key, v);
    else if (key == "lbfgs_history") so.lbfgs_history = static_cast<int>(integer(key, v));
    else if (key == "feasibility_tol") vt.feasibility = number(key, v);
    else if (key == "stationarity_tol") vt.stationarity = number(key, v);
    else if (key == "perturb") {
      rq.po.start_perturbation = number(key, v);
      if (!(rq.po.start_perturbation >= 0 && rq.po.start_perturbation <= 10)) bad_option(key, "must lie in [0, 10]");
    } else if (key == "seed") {
      const long long s = integer(key, v);
      if (s < 0 || s > 2'000'000'000) bad_option(key, "must lie in [0, 2000000000]");
      rq.po.perturbation_seed = static_cast<std::uint64_t>(s);
    } else if (key == "nested") {
      const long long n = integer(key, v);
      if (n < 0 || n > (1 << 30)) bad_option(key, "must be a non-negative edge count");
      rq.nested = static_cast<int>(n);
    } else if (key == "overlap") {
      const auto f = iss::from_string<iss::OverlapForm>(word(key, v));
      if (!f) bad_option(key, "expected " + iss::expected_words<iss::OverlapForm>());
      rq.po.overlap = *f;
    } else if (key == "frame") {
      rq.frame = word(key, v);
      if (rq.frame != "auto" && !iss::from_string<iss::Frame>(rq.frame))
        bad_option(key, "expected auto or " + iss::expected_words<iss::Frame>());
    } else if (key == "elastica") {
      const std::string e = word(key, v);
      if (e != "planar" && e != "full") bad_option(key, "expected planar or full");
      rq.po.planar_elastica = e == "planar";
    } else if (key == "threads") {
      const long long n = integer(key, v);
      if (n < 0 || n > 4096) bad_option(key, "must be a thread count (0: every core)");
      rq.po.threads = static_cast<int>(n);
    } else if (key == "verbose") {
      so.verbose = nb::cast<bool>(v);
    } else {
      so.extra[key] = nb::cast<std::string>(nb::str(v));
    }
  }
  return rq;
}

iss::PipelineResult solve(const iss::Scene& scene, const std::string& solver, const std::string& last_stage,
                          const std::map<std::string, nb::object>& options, const iss::PipelineResult* start,
                          iss::StageCache* cache, const std::string& label) {
  const iss::SolverInfo* s = iss::find_solver(solver);
  if (!s) throw nb::value_error(("iss.solve: " + iss::unknown_solver_message(solver)).c_str());
  const auto last = iss::from_string<iss::StageKind>(last_stage);
  if (!last) throw nb::value_error(("iss.solve: stages: unknown stage '" + last_stage + "'").c_str());
  SolveRequest rq = read_options(options);
  rq.po.last_stage = *last;
  if (rq.frame == "auto")
    iss::set_auto_frame(rq.po, s->needs_hessian, scene);
  else
    rq.po.frame = iss::parse_word<iss::Frame>(rq.frame);
  if (s->needs_hessian && rq.po.frame == iss::Frame::Bishop)
    throw nb::value_error(("iss.solve: frame bishop: " + s->name + " needs exact Hessians, which only the reference "
                           "frame provides").c_str());
  if (start) {
    bool same = !start->stages.empty();
    for (const auto& st : start->stages) {
      same = same && st.strands.size() == scene.strands.size();
      for (size_t k = 0; same && k < st.strands.size(); ++k) same = st.strands[k].id == scene.strands[k].id;
    }
    if (!same) throw nb::value_error("iss.solve: start: its strands are not the scene's (the same ids, in order)");
    rq.po.start = start;
  }
  rq.po.cache = cache;  // reuse what an earlier solve with the same inputs gave (stage_cache.hpp)
  rq.po.run_label = label;
  nb::gil_scoped_release release;  // the pipeline touches no Python object
  return rq.nested > 0 ? iss::run_nested_pipeline(scene, s->name, s->solve, rq.po, rq.nested)
                       : iss::run_pipeline(scene, s->name, s->solve, rq.po);
}

nb::dict stage_dict(const iss::StageResult& st) {
  nb::dict d;
  d["name"] = iss::to_string(st.kind);
  d["status"] = iss::to_string(st.status);
  d["energy"] = st.energy.total();
  d["bending_energy"] = st.energy.bending;
  d["twisting_energy"] = st.energy.twisting;
  d["max_violation"] = st.max_violation;
  d["kkt_residual"] = st.kkt_residual;
  d["stationarity"] = st.stationarity;
  d["stationarity_floor"] = st.stationarity_floor;
  d["stable"] = st.stable;
  d["iterations"] = st.iterations;
  d["subproblems"] = st.subproblems;
  d["largest_subproblem_iterations"] = st.largest_subproblem_iterations;
  d["wall_time_s"] = st.wall_time_s;
  d["solver_exit"] = iss::to_string(st.solver_exit);
  d["solver_message"] = st.solver_message;
  d["reused_from"] = st.reused_from;
  d["reused_subproblems"] = st.reused_subproblems;
  const auto& e = st.evaluations;
  d["evaluations"] = make_dict("energy", e.energy, "gradient", e.gradient, "constraints", e.constraints,
                              "jacobian", e.jacobian, "hessian", e.hessian);
  const size_t nh = st.history.size();
  std::vector<double> it(nh), en(nh), vi(nh), ti(nh), ev(nh), kk(nh);
  for (size_t k = 0; k < nh; ++k) {
    const auto& h = st.history[k];
    it[k] = h.iteration;
    en[k] = h.energy;
    vi[k] = h.max_violation;
    ti[k] = h.time_s;
    ev[k] = static_cast<double>(h.evaluations);
    kk[k] = h.kkt_residual;
  }
  d["history"] = make_dict("iteration", make_array(it, nh, 0), "energy", make_array(en, nh, 0),
                          "max_violation", make_array(vi, nh, 0), "time_s", make_array(ti, nh, 0),
                          "evaluations", make_array(ev, nh, 0), "kkt_residual", make_array(kk, nh, 0));
  nb::list strands;
  for (const auto& s : st.strands) {
    nb::dict sd;
    sd["id"] = s.id;
    sd["vertices"] = vec3_array(s.vertices);
    sd["directors"] = vec3_array(s.directors);
    sd["rest_edge_length"] = s.rest_edge_length;
    sd["stiffness"] = nb::make_tuple(s.stiffness.B1, s.stiffness.B2, s.stiffness.beta);
    sd["bending_energy"] = s.energy.bending;
    sd["twisting_energy"] = s.energy.twisting;
    strands.append(sd);
  }
  d["strands"] = strands;
  nb::list overlaps;
  for (const auto& o : st.overlaps)
    overlaps.append(make_dict("top", o.top, "bottom", o.bottom, "top_vertex", o.top_vertex,
                             "bottom_vertex", o.bottom_vertex, "offset", o.offset));
  d["overlaps"] = overlaps;
  return d;
}

// The file `iss solve --out` writes, through the project's one writer (docs/output-files.md).
void save_result(const iss::PipelineResult& r, const std::string& path) {
  const std::string text = iss::result_to_json(r).dump(1) + "\n";
  nb::gil_scoped_release release;
  iss::write_output_file(path, text);
}

// What `iss check` reads: the result as its file, read back by the file reader.
iss::LoadedResult as_loaded(const iss::PipelineResult& r) {
  return iss::parse_result(iss::result_to_json(r).dump(1), "<result of " + r.scene + ">");
}

nb::dict check(const iss::Scene& scene, const iss::PipelineResult& r) {
  const auto loaded = as_loaded(r);
  iss::CheckReport rep;
  {
    nb::gil_scoped_release release;
    rep = iss::check_result(scene, loaded);
  }
  nb::list stages;
  for (size_t k = 0; k < rep.stages.size(); ++k) {
    const auto& a = rep.stages[k];
    stages.append(make_dict("name", iss::to_string(loaded.stages[k].kind), "energy", a.total.total(),
                           "max_violation", a.max_violation, "kkt_residual", a.verdict.kkt_residual,
                           "stationarity", a.verdict.stationarity.measure, "feasible", a.verdict.feasible,
                           "stationary", a.verdict.stationary, "converged", a.verdict.converged(),
                           "line", rep.lines[k]));
  }
  return make_dict("ok", rep.ok(), "mismatches", rep.mismatches, "stages", stages);
}

nb::list curvatures(const iss::Scene& scene, const iss::PipelineResult& r) {
  const auto loaded = as_loaded(r);
  std::vector<iss::ReducedCurvature> curv;
  {
    nb::gil_scoped_release release;
    curv = iss::result_curvatures(scene, loaded);
  }
  nb::list out;
  for (size_t k = 0; k < curv.size(); ++k)
    out.append(make_dict("name", iss::to_string(loaded.stages[k].kind), "dimension", curv[k].dimension,
                        "eigenvalues", make_array(curv[k].eigenvalues, curv[k].eigenvalues.size(), 0),
                        "what", std::string(curv[k].what())));
  return out;
}

nb::dict strand_forces_dict(const iss::python::StrandForces& f) {
  auto arr = [](const std::vector<double>& v) { return make_array(v, v.size(), 0); };
  return make_dict("id", f.id, "curvature_m1", arr(f.curvature_m1), "curvature_m2", arr(f.curvature_m2),
                  "twist_rate", arr(f.twist_rate), "moment_m1", arr(f.moment_m1),
                  "moment_m2", arr(f.moment_m2), "twisting_moment", arr(f.twisting_moment),
                  "axial_force", arr(f.axial_force));
}

nb::dict internal_forces(const iss::Scene& scene, const iss::PipelineResult& r, size_t stage) {
  if (stage >= r.stages.size()) throw nb::index_error();
  const auto loaded = as_loaded(r);
  iss::python::StageForces f;
  {
    nb::gil_scoped_release release;
    f = iss::python::stage_forces(scene, loaded, stage);
  }
  nb::list strands;
  for (const auto& s : f.strands) strands.append(strand_forces_dict(s));
  return make_dict("strands", strands, "multiplier_residual", f.multiplier_residual);
}

// Curvatures, twist rates and moments of every strand of a stage, from its geometry alone.
nb::list stage_moments(const iss::PipelineResult& r, size_t stage) {
  if (stage >= r.stages.size()) throw nb::index_error();
  nb::list out;
  for (const auto& s : r.stages[stage].strands)
    out.append(strand_forces_dict(
        iss::python::strand_moments(s.id, {s.vertices, s.directors, s.rest_edge_length, s.stiffness})));
  return out;
}

}  // namespace

NB_MODULE(_iss, m) {
  m.doc() = "Native half of the iss package: scenes, the stage pipeline, result files (use `import iss`).";

  // iss::SceneError becomes the package's iss.SceneError (a ValueError with file, json_path, reason).
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const iss::SceneError& e) {
      nb::object cls = nb::module_::import_("iss._errors").attr("SceneError");
      nb::object err = cls(e.file(), e.json_path(), e.reason());
      PyErr_SetObject(cls.ptr(), err.ptr());
    } catch (const iss::OutputError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    }
  });

  nb::class_<iss::Scene>(m, "NativeScene", "A validated iss-scene/1 scene (iss::Scene).")
      .def_ro("name", &iss::Scene::name)
      .def_ro("source", &iss::Scene::source)
      .def("to_json", [](const iss::Scene& s) { return scene_to_json(s).dump(); },
           "The scene as iss-scene/1 JSON text, every field explicit.");
  m.def("parse_scene", &iss::parse_scene, "text"_a, "source"_a,
        "Parses and validates iss-scene/1 text; raises iss.SceneError naming `source` and the JSON path.");
  m.def("read_scene_file", &iss::read_scene_file, "path"_a, "Reads and validates an iss-scene/1 file.");

  nb::class_<iss::PipelineResult>(m, "NativeResult", "A pipeline result (iss::PipelineResult).")
      .def_ro("scene", &iss::PipelineResult::scene)
      .def_ro("solver", &iss::PipelineResult::solver)
      .def("stage_count", [](const iss::PipelineResult& r) { return r.stages.size(); })
      .def("stage", [](const iss::PipelineResult& r, size_t k) {
        if (k >= r.stages.size()) throw nb::index_error();
        return stage_dict(r.stages[k]);
      })
      .def("all_converged", &iss::PipelineResult::all_converged);

  nb::class_<iss::StageCache>(m, "NativeStageCache", "Stage results by a content hash of their inputs (iss::StageCache).")
      .def(nb::init<>())
      .def("size", &iss::StageCache::size)
      .def("clear", &iss::StageCache::clear)
      .def("counts", [](const iss::StageCache& c) {
        const auto& n = c.counts();
        return make_dict("stage_hits", n.stage_hits, "stage_misses", n.stage_misses, "subproblem_hits",
                         n.subproblem_hits, "subproblem_misses", n.subproblem_misses);
      });
  m.def("solve", &solve, "scene"_a, "solver"_a, "last_stage"_a, "options"_a, "start"_a.none(), "cache"_a.none(),
        "label"_a, "Runs the pipeline (the GIL is released while it runs).");
  m.def("save_result", &save_result, "result"_a, "path"_a);
  m.def("load_result", [](const std::string& path) {
    try {
      return iss::to_pipeline_result(iss::read_result_file(path));
    } catch (const std::runtime_error& e) {  // "FILE: PATH: reason"
      throw nb::value_error(e.what());
    }
  }, "path"_a, "Reads an iss-result/1 file; raises ValueError naming the file and JSON path of a bad field.");
  m.def("check", &check, "scene"_a, "result"_a);
  m.def("curvatures", &curvatures, "scene"_a, "result"_a);
  m.def("internal_forces", &internal_forces, "scene"_a, "result"_a, "stage"_a);
  m.def("stage_moments", &stage_moments, "result"_a, "stage"_a);
  m.def("check_output_target", &iss::check_output_target, "path"_a,
        "Raises OSError when `path` could not be written by write_output_file (docs/output-files.md).");
  m.def("write_output_file", [](const std::string& path, nb::bytes content) {
    const std::string_view text(content.c_str(), content.size());
    nb::gil_scoped_release release;
    iss::write_output_file(path, text);
  }, "path"_a, "content"_a, "Writes `content` whole or not at all, by the project's one writer (docs/output-files.md).");
  m.def("solvers", [] {
    nb::list out;
    for (const auto& s : iss::all_solvers())
      out.append(nb::make_tuple(s.name, s.description, s.needs_hessian, true));
    for (const auto& s : iss::absent_solvers())
      out.append(nb::make_tuple(s.name, "not part of this build (configure with -D" + s.option + "=ON)", false, false));
    return out;
  });
}
