#pragma once
// Simulation::Impl: the state and the machinery both time schemes share (contacts, the law and
// the solve at a state, sampling, the stop test, checkpoints), and the TimeScheme interface. The
// schemes are in scheme_quasi_static.cpp and scheme_explicit.cpp; simulation.cpp has the rest.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>

#include "sinter/binary_io.hpp"
#include "sinter/cholesky_preconditioner.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/simulation.hpp"
#include "sinter/tables.hpp"
#include "sinter/temperature.hpp"

namespace sinter {

constexpr std::uint64_t kCheckpointMagic = 0x54504b4352544e53ull;  // "SNTRCKPT"
constexpr std::uint32_t kCheckpointVersion = 3;  // 2: error control and solver counters; 3: out-of-range classes
const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Fingerprint of the parameters a checkpoint must be continued with (simulation.cpp).
std::string params_fingerprint(const SimulationParams& p);
// Throws InputError naming the first parameter out of range (simulation.cpp).
void validate_params(const SimulationParams& p);
// The shipped tables for the material's angle, or model.table_path read once per process.
const EquilibriumSurfaces& tables_for(const SimulationParams& p);

// One time scheme: advances the run by one step (its evaluations, the observation at the step's
// start, the step itself) and returns false once the run has stopped. Its state between steps is
// Impl's (the error control's dt_next, the explicit scheme's inertia ratio), so a checkpoint holds it.
class TimeScheme {
 public:
  virtual ~TimeScheme() = default;
  virtual bool step(Simulation::Impl& s) const = 0;
};
std::unique_ptr<TimeScheme> make_quasi_static_scheme();  // scheme_quasi_static.cpp
std::unique_ptr<TimeScheme> make_explicit_scheme();      // scheme_explicit.cpp
std::unique_ptr<TimeScheme> make_time_scheme(const SimulationParams& p);

struct Simulation::Impl {
  SimulationParams params;
  const EquilibriumSurfaces* tables = nullptr;
  TemperatureProgram program{TemperatureProgramSpec{}};
  int n = 0;
  int threads = 1;

  // State (particles in spatially sorted order; id maps to the input order).
  std::vector<Vec3> x;
  std::vector<double> r;
  std::vector<int> id;
  double box = 0, t = 0;
  long step_count = 0;
  Eigen::VectorXd q;  // last solution, warm start
  NeighborList list;
  long rebuilds_since_sort = 0;
  std::vector<std::uint64_t> prev_contact_keys;  // sorted (i * n + j) of the previous evaluation
  bool have_prev_contacts = false;

  double dt_next = 0;  // error control's next trial step (0: none yet)

  // Cholesky preconditioner: the factor, the state it was made at (to make it again, bitwise,
  // after a restore: contact pairs, positions, box, time) and the cost of the CG iterations it
  // has let through since, beyond what a fresh factor needs.
  CholeskyPreconditioner chol;
  std::vector<std::pair<int, int>> chol_pairs;
  std::vector<Vec3> chol_x;
  double chol_box = 0, chol_t = 0, chol_excess_s = 0;
  long factorizations = 0;
  bool factor_saved() const { return !chol_x.empty(); }  // a factor was made and not dropped
  long solves = 0, rejected_steps = 0;

  // Counters and outputs.
  long formed_since_sample = 0, lost_since_sample = 0;
  long law_evaluations = 0, out_of_range_evaluations = 0, cg_iterations_total = 0;
  OutOfRangeClasses out_of_range_classes;  // of out_of_range_evaluations
  std::vector<Sample> samples;
  std::array<double, 4> t_cross{kNaN, kNaN, kNaN, kNaN};
  double wall_before = 0;  // wall time of earlier (restored) segments
  bool stopped = false;
  Failure failure = Failure::none;
  std::string failure_message, stop_reason;
  double volume_solid = 0;

  // Scratch of the current evaluation.
  std::vector<ContactGeometry> contacts;
  std::vector<int> z;
  QuasiStaticSystem sys;
  SolveReport last_solve;
  std::chrono::steady_clock::time_point wall_start = std::chrono::steady_clock::now();

  double density() const { return density_in_box(box); }
  double density_in_box(double L) const { return volume_solid / (L * L * L); }
  double wall_now() const {
    return wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  }

  void init(const Configuration& c, const SimulationParams& p) {
    c.validate("packing");
    validate_params(p);
    params = p;
    scheme = make_time_scheme(p);
    threads = p.threads;
    tables = &tables_for(p);
    program = TemperatureProgram(p.temperature);
    n = static_cast<int>(c.size());
    box = c.box_m;
    x = c.position_m;
    r = c.radius_m;
    id.resize(n);
    for (int i = 0; i < n; ++i) {
      id[i] = i;
      for (int k = 0; k < 3; ++k) x[i][k] -= box * std::floor(x[i][k] / box);
    }
    for (double ri : r) volume_solid += 4.0 / 3.0 * kPi * ri * ri * ri;
    q.setZero(6 * static_cast<Eigen::Index>(n) + 1);
  }

  double skin() const { return params.neighbor_skin_fraction * *std::max_element(r.begin(), r.end()); }

  // Reorders particles by cell (spatial locality for the contact and gather loops).
  void spatial_sort() {
    CellList cl;
    const double rmax = *std::max_element(r.begin(), r.end());
    cl.build(x, box, std::min(0.5 * box, params.model.contact_eta * 2 * rmax + skin()));
    const std::vector<int>& order = cl.cell_particles();
    std::vector<int> new_index(n);
    for (int k = 0; k < n; ++k) new_index[order[k]] = k;
    auto permute = [&](auto& v) {
      auto old = v;
      for (int k = 0; k < n; ++k) v[k] = old[order[k]];
    };
    permute(x);
    permute(r);
    permute(id);
    Eigen::VectorXd q_old = q;
    for (int k = 0; k < n; ++k) q.segment<6>(6 * k) = q_old.segment<6>(6 * order[k]);
    for (auto& key : prev_contact_keys) {
      const int i = new_index[key / n], j = new_index[key % n];
      key = static_cast<std::uint64_t>(std::min(i, j)) * n + std::max(i, j);
    }
    std::sort(prev_contact_keys.begin(), prev_contact_keys.end());
    drop_factor();  // its unknowns were in the old order
  }

  void ensure_list() {
    if (!list.needs_rebuild(x, box)) return;
    if (list.builds() == 0 || ++rebuilds_since_sort >= params.sort_every_rebuilds) {
      spatial_sort();
      rebuilds_since_sort = 0;
    }
    list.build(x, r, box, params.model.contact_eta, skin(), threads);
  }

  // Contacts, coordination, law and solve at positions xs, box L, time ts. Returns false on failure.
  // Contacts, coordination and the assembled system (law, rows, rhs) at positions xs, box L, time ts.
  // Coordination of the contacts cs and the system of the law at time ts on them, into zs and s
  // (shared by the step's evaluation and the remaking of a saved factor: the same arithmetic).
  void assemble_system(const std::vector<ContactGeometry>& cs, double L, double ts, double drag_rel,
                       std::vector<int>& zs, QuasiStaticSystem& s) const {
    zs.assign(n, 0);
    for (const auto& c : cs) ++zs[c.i], ++zs[c.j];
    const double mean_z = n ? 2.0 * cs.size() / n : 0;
    const ContactLaw law = ContactLaw::at(params.material, params.model, *tables, program.at(ts), mean_z);
    const Preconditioner own = params.quasi_static.preconditioner == Preconditioner::incomplete_cholesky
                                   ? Preconditioner::incomplete_cholesky
                                   : Preconditioner::block_jacobi;  // cholesky: the fallback's
    s.rotational_drag_rel = params.scheme == "quasi_static" ? params.quasi_static.rotational_drag : 0;
    s.assemble(cs, r, zs, law, L * L * L, params.applied_pressure_Pa, drag_rel, own, threads);
  }

  bool assemble_at(const std::vector<Vec3>& xs, double L, double ts, double drag_rel) {
    list.find_contacts(xs, r, L, contacts, threads);
    assemble_system(contacts, L, ts, drag_rel, z, sys);
    const double mean_z = n ? 2.0 * contacts.size() / n : 0;
    law_evaluations += static_cast<long>(contacts.size());
    out_of_range_evaluations += sys.out_of_range;
    out_of_range_classes += sys.out_of_range_classes;
    if (contacts.empty()) return fail(Failure::singular, "no contacts in the packing: nothing can sinter");
    // Without tangential viscosity (eta_t = mu x ... for both tangential laws) the contacts are
    // central dashpots: Z N / 2 constraints on 3 N translations leave a mechanism below Z = 6,
    // resisted by the background drag alone (the run would crawl in ever shorter steps).
    if (params.material.tangential_viscosity_mu == 0 && mean_z < 6)
      return fail(Failure::singular, "tangential_viscosity_mu = 0 at mean Z = " + std::to_string(mean_z) +
                                         " < 6: central contacts alone leave the network a mechanism");
    return true;
  }

  // ---- Cholesky preconditioner: when to factorise ----
  // A fresh factor solves in ~3 iterations (box coupling); iterations beyond that are what an
  // aged factor costs. Refactorise once their cost since the last factorisation exceeds that of
  // one factorisation (rent-or-buy: at most twice the best policy in hindsight). Costs are
  // modelled, not timed, so that the policy (and the run) is deterministic: factorisation at
  // kFactorFlops flop/s (BLAS-3), a CG iteration at kSolveFlops flop/s on the factor's two
  // triangular solves plus the matrix-free product.
  static constexpr int kFreshFactorIterations = 4;
  static constexpr double kFactorFlops = 5e9, kSolveFlops = 0.7e9, kApplyPerContact_s = 3e-8;
  double factor_cost_s() const { return chol.stats().factor_flops / kFactorFlops; }
  double factor_iteration_s() const {
    return 4 * chol.stats().factor_nnz / kSolveFlops + kApplyPerContact_s * double(sys.rows().size());
  }
  void drop_factor() {
    chol.reset();
    chol_pairs.clear();
    chol_x.clear();
    chol_excess_s = 0;
  }

  // The factor for the system just assembled at (xs, L, ts): the kept one unless it is due for
  // renewal (or was lost in a restore: then it is made again from its own state). Null when the
  // factorisation fails (CG falls back to block-Jacobi for this solve).
  const CholeskyPreconditioner* factor_for(const std::vector<Vec3>& xs, double L, double ts) {
    if (factor_saved() && !chol.ready()) remake_factor();
    if (!chol.ready() || chol_excess_s > factor_cost_s()) {
      chol_pairs.resize(contacts.size());
      for (std::size_t c = 0; c < contacts.size(); ++c) chol_pairs[c] = {contacts[c].i, contacts[c].j};
      chol_x = xs;
      chol_box = L;
      chol_t = ts;
      chol_excess_s = 0;
      ++factorizations;
      if (!chol.factorize(sys)) drop_factor();  // not positive definite to CHOLMOD: block-Jacobi
    }
    return chol.ready() ? &chol : nullptr;
  }

  // The system of the factor's saved state assembled again (same contacts, law and arithmetic).
  void remake_factor() {
    std::vector<ContactGeometry> cs(chol_pairs.size());
    for (std::size_t c = 0; c < chol_pairs.size(); ++c) {
      const auto [i, j] = chol_pairs[c];
      cs[c] = pair_geometry(i, j, minimum_image(chol_x[j] - chol_x[i], chol_box));
    }
    std::vector<int> zc;
    QuasiStaticSystem s0;
    s0.law_kernel = sys.law_kernel;
    assemble_system(cs, chol_box, chol_t, params.quasi_static.background_drag, zc, s0);
    chol.factorize(s0);
  }

  // Quasi-static: assemble and solve K q = b at (xs, L, ts).
  bool evaluate(const std::vector<Vec3>& xs, double L, double ts, Eigen::VectorXd& qs) {
    if (!assemble_at(xs, L, ts, params.quasi_static.background_drag)) return false;
    if (sys.singular_particle >= 0)
      return fail(Failure::singular,
                  "particle " + std::to_string(id[sys.singular_particle]) + " (Z = " +
                      std::to_string(z[sys.singular_particle]) +
                      ") has a motion without resistance (no contact, or with Z <= 2 the rotation about "
                      "the line through its contact points) " +
                      (params.quasi_static.background_drag > 0
                           ? "that background_drag = " + std::to_string(params.quasi_static.background_drag) +
                                 " (rotational_drag = " + std::to_string(params.quasi_static.rotational_drag) +
                                 ") resists too weakly (a block pivot below half of what the drag guarantees, or below 1e-15)"
                           : "and background_drag = 0 (rotational_drag = " +
                                 std::to_string(params.quasi_static.rotational_drag) + ")"));
    const CholeskyPreconditioner* direct = nullptr;
    if (params.quasi_static.preconditioner == Preconditioner::cholesky) direct = factor_for(xs, L, ts);
    last_solve = solve(sys, qs, params.quasi_static.cg_tolerance, params.quasi_static.cg_max_iterations, direct);
    cg_iterations_total += last_solve.iterations;
    ++solves;
    if (direct) chol_excess_s += std::max(0, last_solve.iterations - kFreshFactorIterations) * factor_iteration_s();
    if (!last_solve.finite) return fail(Failure::non_finite, "the velocity solve produced non-finite values");
    if (!last_solve.converged && last_solve.residual > 100 * params.quasi_static.cg_tolerance)
      return fail(Failure::solver_stalled, "CG did not converge: relative residual " +
                                               std::to_string(last_solve.residual) + " after " +
                                               std::to_string(last_solve.iterations) + " iterations");
    return true;
  }

  bool fail(Failure f, std::string msg) {
    failure = f;
    failure_message = std::move(msg);
    stop_reason = "failure";
    stopped = true;
    return false;
  }

  void count_contact_changes() {
    std::vector<std::uint64_t> keys(contacts.size());
    for (std::size_t c = 0; c < contacts.size(); ++c)
      keys[c] = static_cast<std::uint64_t>(contacts[c].i) * n + contacts[c].j;
    // Already ascending: the neighbour list is sorted by (i, j) and contacts keep its order.
    if (have_prev_contacts) {
      std::size_t a = 0, b = 0;
      long common = 0;
      while (a < prev_contact_keys.size() && b < keys.size()) {
        if (prev_contact_keys[a] == keys[b]) ++common, ++a, ++b;
        else if (prev_contact_keys[a] < keys[b]) ++a;
        else ++b;
      }
      lost_since_sample += static_cast<long>(prev_contact_keys.size()) - common;
      formed_since_sample += static_cast<long>(keys.size()) - common;
    }
    prev_contact_keys = std::move(keys);
    have_prev_contacts = true;
  }

  Sample make_sample() const {
    Sample s;
    s.step = step_count;
    s.t_s = t;
    s.temperature_K = program.at(t);
    s.density = density();
    s.mean_z = n ? 2.0 * contacts.size() / n : 0;
    s.box_m = box;
    s.strain_rate_1_s = q.size() ? q[q.size() - 1] : 0;
    double sum = 0, sq = 0;
    for (double v : sys.neck_ratio()) sum += v, sq += v * v;
    const double nc = static_cast<double>(sys.neck_ratio().size());
    if (nc > 0) {
      s.neck_ratio_mean = sum / nc;
      s.neck_ratio_sd = std::sqrt(std::max(0.0, sq / nc - s.neck_ratio_mean * s.neck_ratio_mean));
    }
    s.contacts = static_cast<long>(contacts.size());
    s.contacts_formed = formed_since_sample;
    s.contacts_lost = lost_since_sample;
    s.solver_iterations = last_solve.iterations;
    s.solver_residual = last_solve.residual;
    s.inertia_ratio = inertia_ratio;
    s.background_drag_N_s_m = sys.drag;
    s.out_of_range_fraction = law_evaluations ? double(out_of_range_evaluations) / law_evaluations : 0;
    s.wall_s = wall_now();
    for (int zi : z) ++s.z_histogram[std::min(zi, kZHistogramBins - 1)];
    return s;
  }

  bool stop_criterion_met() {
    const StopCriteria& sc = params.stop;
    if (sc.density > 0 && density() >= sc.density) return stop_reason = "density", true;
    if (sc.time_s > 0 && t >= sc.time_s * (1 - 1e-12)) return stop_reason = "time", true;
    if (sc.steps > 0 && step_count >= sc.steps) return stop_reason = "steps", true;
    return false;
  }

  bool sample_due() const {
    if (samples.empty()) return true;
    const Sample& last = samples.back();
    return density() - last.density >= params.output.every_density ||
           t - last.t_s >= params.output.every_time_s ||
           (early_sampling() && density() - last.density >= params.output.early_every_density);
  }

  // Inside the early-sampling window (OutputOptions::early_every_density).
  bool early_sampling() const {
    const OutputOptions& o = params.output;
    return o.early_every_density > 0 && !samples.empty() && density() < samples.front().density + o.early_window_density;
  }

  // Time step from velocities qs (and, if given, a second velocity field qs2: the smaller step
  // of the two, in one pass over the contacts): the largest contact displacement <=
  // max_step_strain R*, the temperature change <= max_dT, dt <= max_dt, and no step across a
  // temperature breakpoint or the stop time.
  double choose_dt(const Eigen::VectorXd& qs, double max_step_strain, double max_dT, double max_dt,
                   const Eigen::VectorXd* qs2 = nullptr) const {
    double vmax_over_r = 0;
    for (std::size_t c = 0; c < sys.rows().size(); ++c) {
      const ContactRow& row = sys.rows()[c];
      double v = sys.relative_velocity(c, qs.data()).norm();
      if (qs2) v = std::max(v, sys.relative_velocity(c, qs2->data()).norm());
      vmax_over_r = std::max(vmax_over_r, v / ContactLaw::effective_radius(r[row.i], r[row.j]));
    }
    double dt = max_dt;
    if (vmax_over_r > 0) dt = std::min(dt, max_step_strain / vmax_over_r);
    return cap_dt(dt, max_dT);
  }

  bool dt_ok(double dt) {
    if (dt > 1e-30 * std::max(1.0, t) && std::isfinite(dt)) return true;
    return fail(Failure::step_underflow, "time step underflow (dt = " + std::to_string(dt) + " s)");
  }

  double cap_dt(double dt, double max_dT) const {
    const double rate = std::abs(program.rate_at(t));
    if (rate > 0 && max_dT > 0) dt = std::min(dt, max_dT / rate);
    // Early sampling: a step raises the density by about -3 rho edot dt (edot: the box rate of
    // the current velocities); keep that within one sample interval.
    if (early_sampling() && q.size() > 0 && q[q.size() - 1] < 0)
      dt = std::min(dt, params.output.early_every_density / (-3 * density() * q[q.size() - 1]));
    const double tb = program.next_breakpoint(t);
    if (tb - t > 0 && tb - t < dt) dt = tb - t;
    if (params.stop.time_s > 0 && params.stop.time_s - t > 0) dt = std::min(dt, params.stop.time_s - t);
    return dt;
  }

  // Positions after moving with solution qs for dt (affine part as an exact box scaling).
  void advance(const std::vector<Vec3>& x0, double L0, const Eigen::VectorXd& qs, double dt,
               std::vector<Vec3>& x1, double& L1) const {
    const double scale = std::exp(qs[qs.size() - 1] * dt);
    L1 = L0 * scale;
    x1.resize(n);
    for (int i = 0; i < n; ++i) {
      Vec3 p = x0[i] * scale + qs.segment<3>(6 * i) * dt;
      for (int k = 0; k < 3; ++k) p[k] -= L1 * std::floor(p[k] / L1);
      x1[i] = p;
    }
  }

  void record_crossings(double t0, double rho0, double t1, double rho1) {
    for (int k = 0; k < 4; ++k) {
      const double level = kSummaryDensities[k];
      if (std::isnan(t_cross[k]) && rho0 < level && rho1 >= level)
        t_cross[k] = t0 + (t1 - t0) * (level - rho0) / (rho1 - rho0);
    }
  }

  // After the evaluation at the start of a step (shared by both schemes): contact changes, the
  // sample when due, and the stop test. Returns false when the run has stopped.
  bool observe_and_continue() {
    count_contact_changes();
    const bool done = stop_criterion_met();
    if (sample_due() || done) {
      samples.push_back(make_sample());
      formed_since_sample = lost_since_sample = 0;
    }
    if (done) stopped = true;
    return !done;
  }

  void commit_step(std::vector<Vec3> x1, double L1, double dt) {
    const double rho0 = density(), t0 = t;
    x = std::move(x1);
    box = L1;
    t += dt;
    ++step_count;
    record_crossings(t0, rho0, t, density());
  }

  // The time scheme, chosen once from params.scheme when the run starts or is restored.
  std::unique_ptr<TimeScheme> scheme;
  bool step() {
    if (stopped) return false;
    return scheme->step(*this);
  }

  bool evaluate_predicted(const std::vector<Vec3>& x1, double L1, double t1, Eigen::VectorXd& q1) {
    if (list.needs_rebuild(x1, L1)) list.build(x1, r, L1, params.model.contact_eta, skin(), threads);
    return evaluate(x1, L1, t1, q1);
  }

  // ---- quasi-static scheme (scheme_quasi_static.cpp) ----
  bool quasi_static_step();
  double local_error(const Eigen::VectorXd& q1, const Eigen::VectorXd& q2, double dt) const;
  bool error_controlled_step();

  // ---- explicit scheme (scheme_explicit.cpp) ----
  Eigen::VectorXd inv_mass;  // per degree of freedom; 0 freezes a dof without resistance
  double inertia_ratio = 0;  // |M dq/dt| / |b| of the last explicit step (a sample field)
  void compute_masses(double dt);
  Eigen::VectorXd generalised_force(const Eigen::VectorXd& qs) const;
  bool explicit_step();

  // ---- checkpoint ----
  std::string serialize() const {
    ByteWriter w;
    w.put(kCheckpointMagic);
    w.put(kCheckpointVersion);
    w.put_string(params_fingerprint(params));
    w.put(n);
    w.put_vector(x);
    w.put_vector(r);
    w.put_vector(id);
    w.put(box);
    w.put(t);
    w.put(step_count);
    w.put_vector(std::vector<double>(q.data(), q.data() + q.size()));
    const NeighborList::Saved s = list.save();
    w.put_vector(s.pairs);
    w.put_vector(s.x_ref);
    w.put(s.box_ref);
    w.put(s.eta);
    w.put(s.skin);
    w.put(s.rc_max);
    w.put(s.builds);
    w.put(rebuilds_since_sort);
    w.put_vector(prev_contact_keys);
    w.put(have_prev_contacts);
    w.put(formed_since_sample);
    w.put(lost_since_sample);
    w.put(law_evaluations);
    w.put(out_of_range_evaluations);
    w.put(out_of_range_classes);
    w.put(cg_iterations_total);
    w.put_vector(samples);
    w.put(t_cross);
    w.put(wall_now());
    w.put(stopped);
    w.put(static_cast<int>(failure));
    w.put_string(failure_message);
    w.put_string(stop_reason);
    w.put(volume_solid);
    w.put(inertia_ratio);
    w.put(dt_next);
    w.put(solves);
    w.put(rejected_steps);
    w.put_vector(chol_pairs);
    w.put_vector(chol_x);
    w.put(chol_box);
    w.put(chol_t);
    w.put(chol_excess_s);
    w.put(factorizations);
    return w.finish_with_checksum();
  }

  void deserialize(const std::string& path, const SimulationParams& p) {
    ByteReader rd(read_file_bytes(path), path);
    if (rd.get<std::uint64_t>() != kCheckpointMagic) throw InputError(path + ": not a sinter checkpoint");
    const auto version = rd.get<std::uint32_t>();
    if (version != kCheckpointVersion)
      throw InputError(path + ": checkpoint version " + std::to_string(version) + ", this build reads " +
                       std::to_string(kCheckpointVersion));
    if (rd.get_string() != params_fingerprint(p))
      throw InputError(path + ": checkpoint was written with different parameters");
    validate_params(p);
    params = p;
    scheme = make_time_scheme(p);
    threads = p.threads;
    tables = &tables_for(p);
    program = TemperatureProgram(p.temperature);
    n = rd.get<int>();
    x = rd.get_vector<Vec3>();
    r = rd.get_vector<double>();
    id = rd.get_vector<int>();
    box = rd.get<double>();
    t = rd.get<double>();
    step_count = rd.get<long>();
    const auto qv = rd.get_vector<double>();
    q = Eigen::Map<const Eigen::VectorXd>(qv.data(), static_cast<Eigen::Index>(qv.size()));
    NeighborList::Saved s;
    s.pairs = rd.get_vector<std::pair<int, int>>();
    s.x_ref = rd.get_vector<Vec3>();
    s.box_ref = rd.get<double>();
    s.eta = rd.get<double>();
    s.skin = rd.get<double>();
    s.rc_max = rd.get<double>();
    s.builds = rd.get<long>();
    list.restore(std::move(s));
    rebuilds_since_sort = rd.get<long>();
    prev_contact_keys = rd.get_vector<std::uint64_t>();
    have_prev_contacts = rd.get<bool>();
    formed_since_sample = rd.get<long>();
    lost_since_sample = rd.get<long>();
    law_evaluations = rd.get<long>();
    out_of_range_evaluations = rd.get<long>();
    out_of_range_classes = rd.get<OutOfRangeClasses>();
    cg_iterations_total = rd.get<long>();
    samples = rd.get_vector<Sample>();
    t_cross = rd.get<std::array<double, 4>>();
    wall_before = rd.get<double>();
    stopped = rd.get<bool>();
    failure = static_cast<Failure>(rd.get<int>());
    failure_message = rd.get_string();
    stop_reason = rd.get_string();
    volume_solid = rd.get<double>();
    inertia_ratio = rd.get<double>();
    dt_next = rd.get<double>();
    solves = rd.get<long>();
    rejected_steps = rd.get<long>();
    chol_pairs = rd.get_vector<std::pair<int, int>>();
    chol_x = rd.get_vector<Vec3>();
    chol_box = rd.get<double>();
    chol_t = rd.get<double>();
    chol_excess_s = rd.get<double>();
    factorizations = rd.get<long>();
    if (factor_saved() && (chol_x.size() != std::size_t(n) ||
                      std::any_of(chol_pairs.begin(), chol_pairs.end(), [&](const auto& p) {
                        return p.first < 0 || p.second < 0 || p.first >= n || p.second >= n;
                      })))
      throw InputError(path + ": inconsistent checkpoint contents (preconditioner state)");
    if (!rd.at_end() || n < 0 || x.size() != std::size_t(n) || r.size() != std::size_t(n) ||
        id.size() != std::size_t(n) || q.size() != 6 * n + 1 ||
        out_of_range_classes.total() != out_of_range_evaluations)
      throw InputError(path + ": inconsistent checkpoint contents");
    wall_start = std::chrono::steady_clock::now();
  }
};

}  // namespace sinter
