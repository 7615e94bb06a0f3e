// Law pass outputs hashed per case, to compare two builds bit for bit (docs/benchmarks.md
// section 16; not built by CMake). Every kernel, both size mappings and tangential laws, pair-mean
// and fixed Z, 1-3 threads, 0-8 contacts cut off the end (every remainder length), on packing files
// compressed affinely (s over the tables), and the synthetic sweep of the kernel test (NaN geometry).
// Build against each tree's solver library, run both, compare the outputs:
//   g++ -std=gnu++20 -O2 -fopenmp -Isolver/include -Itests -I/usr/include/suitesparse -isystem /usr/include/eigen3 \
//       bench/law_pass_hashes.cpp build/release/solver/libsinter_solver.a -lcholmod -lsuitesparseconfig -lcrypto -o /tmp/lph
//   /tmp/lph A.sinp B.sinp > new.txt     # the same with the other tree's build > old.txt; cmp old.txt new.txt
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "sinter/configuration.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/reference.hpp"
#include "support/law_sweep.hpp"

using namespace sinter;

static std::uint64_t fnv(const void* p, std::size_t n, std::uint64_t h = 1469598103934665603ull) {
  const unsigned char* b = static_cast<const unsigned char*>(p);
  for (std::size_t k = 0; k < n; ++k) h = (h ^ b[k]) * 1099511628211ull;
  return h;
}

static void run(const char* tag, const std::vector<ContactGeometry>& all, const std::vector<double>& radius,
                const std::vector<int>& z, double V) {
  const LawKernel kernels[] = {LawKernel::baseline, LawKernel::avx2, LawKernel::avx512};
  for (SizeMapping sm : {SizeMapping::overlap, SizeMapping::paper_literal})
    for (TangentialLaw tl : {TangentialLaw::martin, TangentialLaw::scaled_normal})
      for (ContactZ cz : {ContactZ::pair_mean, ContactZ::fixed}) {
        ModelOptions o;
        o.size_mapping = sm, o.tangential_law = tl, o.contact_z = cz, o.z_fixed = 7.5;
        const ContactLaw law = ContactLaw::at(Material{}, o, shipped_equilibrium_surfaces(), 1500, 6);
        for (int trunc = 0; trunc < 9; ++trunc)
          for (int threads : {1, 2, 3}) {
            if (trunc > 0 && threads > 1 && sm != SizeMapping::overlap) continue;
            std::vector<ContactGeometry> contacts(all.begin(), all.end() - trunc);
            std::vector<int> zz = z;  // counts may not match after truncation: the fallback path
            for (int k = 0; k < 3; ++k) {
              QuasiStaticSystem sys;
              sys.law_kernel = kernels[k];
              sys.assemble_law(contacts, radius, zz, law, 1e-6, threads);
              sys.assemble_incidence_rhs(radius, V, 0, 1e-6);
              std::uint64_t h = fnv(sys.rows().data(), sys.rows().size() * sizeof(ContactRow));
              h = fnv(sys.sintering_force().data(), sys.sintering_force().size() * 8, h);
              h = fnv(sys.neck_ratio().data(), sys.neck_ratio().size() * 8, h);
              h = fnv(sys.rhs().data(), sys.rhs().size() * 8, h);
              const double sums[] = {sys.mean_eta_n, sys.drag, sys.drag_box};
              h = fnv(sums, sizeof sums, h);
              h = fnv(&sys.out_of_range, sizeof sys.out_of_range, h);
              std::printf("%s sm%d tl%d cz%d trunc%d thr%d kernel%d oor=%ld eta=%.17g box=%.17g rhs=%.17g hash=%016llx\n", tag,
                          int(sm), int(tl), int(cz), trunc, threads, k, sys.out_of_range, sys.mean_eta_n, sys.drag_box,
                          sys.rhs()[sys.dofs() - 1], (unsigned long long)h);
            }
          }
      }
}

int main(int argc, char** argv) {
  for (int a = 1; a < argc; ++a) {
    const Configuration c0 = read_configuration(argv[a]);
    for (double f : {1.0, 0.97, 0.93, 0.88}) {
      Configuration c = c0;
      c.box_m *= f;
      for (auto& x : c.position_m) x *= f;  // affine compression: deeper overlaps, s over the tables
      NeighborList nl;
      double rmax = 0;
      for (double r : c.radius_m) rmax = std::max(rmax, r);
      nl.build(c.position_m, c.radius_m, c.box_m, 1.008, 0.05 * rmax, 1);
      std::vector<ContactGeometry> contacts;
      nl.find_contacts(c.position_m, c.radius_m, c.box_m, contacts, 1);
      const auto z = reference::coordination(contacts, c.size());
      char tag[256];
      std::snprintf(tag, sizeof tag, "%s@%.2f(n=%zu)", argv[a], f, contacts.size());
      run(tag, contacts, c.radius_m, z, std::pow(c.box_m, 3));
    }
  }
  const test::LawSweep w = test::law_sweep();  // the kernel test's contacts
  run("sweep", w.contacts, w.radius, w.z, 1e-18);
}
