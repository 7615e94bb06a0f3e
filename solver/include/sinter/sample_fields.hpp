#pragma once
// The one list of Sample's fields, in output order. The CSV writer (sample_csv.cpp), the child's
// result JSON (campaign/worker.cpp) and the store's sample table and `curves` view
// (campaign/store.cpp) are all written from it; a checkpoint stores Sample as a whole (bytes), so
// it needs no list. A new field of Sample goes here (and, for the store, into a migration that
// adds its column); the static_assert below and tests/test_sample_fields.cpp fail until it is.
#include <cstddef>
#include <tuple>
#include <type_traits>

#include "sinter/simulation.hpp"

namespace sinter {

template <class T>
struct SampleField {
  using type = T;
  static constexpr bool is_histogram = std::is_same_v<T, std::array<int, kZHistogramBins>>;
  const char* name;       // CSV column, JSON key and store column
  T Sample::*member;
  const char* csv_format;  // printf conversion of the CSV column (z_histogram: of each bin)
};

// The order of the CSV columns; JSON keys and store columns are named, so order does not matter
// there. (Not the declaration order: the CSV kept its columns when inertia_ratio joined it.)
inline constexpr auto kSampleFields = std::make_tuple(
    SampleField<long>{"step", &Sample::step, "%ld"},
    SampleField<double>{"t_s", &Sample::t_s, "%.10g"},
    SampleField<double>{"temperature_K", &Sample::temperature_K, "%.8g"},
    SampleField<double>{"density", &Sample::density, "%.10g"},
    SampleField<double>{"mean_z", &Sample::mean_z, "%.8g"},
    SampleField<double>{"box_m", &Sample::box_m, "%.10g"},
    SampleField<double>{"strain_rate_1_s", &Sample::strain_rate_1_s, "%.8g"},
    SampleField<double>{"neck_ratio_mean", &Sample::neck_ratio_mean, "%.8g"},
    SampleField<double>{"neck_ratio_sd", &Sample::neck_ratio_sd, "%.8g"},
    SampleField<long>{"contacts", &Sample::contacts, "%ld"},
    SampleField<long>{"contacts_formed", &Sample::contacts_formed, "%ld"},
    SampleField<long>{"contacts_lost", &Sample::contacts_lost, "%ld"},
    SampleField<int>{"solver_iterations", &Sample::solver_iterations, "%d"},
    SampleField<double>{"solver_residual", &Sample::solver_residual, "%.4g"},
    SampleField<double>{"inertia_ratio", &Sample::inertia_ratio, "%.6g"},
    SampleField<double>{"out_of_range_fraction", &Sample::out_of_range_fraction, "%.6g"},
    SampleField<double>{"background_drag_N_s_m", &Sample::background_drag_N_s_m, "%.4g"},
    SampleField<double>{"wall_s", &Sample::wall_s, "%.4g"},
    SampleField<std::array<int, kZHistogramBins>>{"z_histogram", &Sample::z_histogram, "%d"});

inline constexpr std::size_t kSampleFieldCount = std::tuple_size_v<decltype(kSampleFields)>;

// Calls f(field) for each field in order; f is generic over SampleField<T>.
template <class F>
constexpr void for_each_sample_field(F&& f) {
  std::apply([&](const auto&... field) { (f(field), ...); }, kSampleFields);
}

namespace detail {
// Converts to anything: counts the initialisers an aggregate accepts (its number of members).
struct AnyMember {
  template <class T>
  constexpr operator T() const;  // never defined: unevaluated use only
};
template <class T, class... A>
constexpr std::size_t aggregate_member_count() {
  if constexpr (requires { T{A{}..., AnyMember{}}; })
    return aggregate_member_count<T, A..., AnyMember>();
  else
    return sizeof...(A);
}
}  // namespace detail

static_assert(std::is_aggregate_v<Sample>);
static_assert(detail::aggregate_member_count<Sample>() == kSampleFieldCount,
              "a member of Sample is missing from kSampleFields");

}  // namespace sinter
