#pragma once
// A preconditioner of the 6N particle unknowns of the quasi-static system, built outside the
// system (the box unknown keeps its diagonal): the sparse Cholesky factor and the smoothed
// aggregation multigrid implement it; CG takes either.
namespace sinter {

class ParticlePreconditioner {
 public:
  virtual ~ParticlePreconditioner() = default;
  virtual bool ready() const = 0;
  virtual long dofs() const = 0;
  // z = P^-1 r on the 6 N particle unknowns.
  virtual void solve(const double* r, double* z) const = 0;
};

}  // namespace sinter
