# The physics library: no JSON, no SQLite, no campaigns.
file(GLOB SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sinter_solver STATIC ${SOLVER_SOURCES})
target_include_directories(sinter_solver PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# CHOLMOD (SuiteSparse, Debian's libsuitesparse-dev): the sparse Cholesky preconditioner.
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
target_include_directories(sinter_solver PUBLIC ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(sinter_solver PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX
  ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY} PRIVATE OpenSSL::Crypto)
target_compile_definitions(sinter_solver PUBLIC
  SINTER_DATA_DIR="${SINTER_DATA_DIR}" SINTER_MODEL_VERSION="${SINTER_MODEL_VERSION}")
# sqrt without the errno branch in the generator's pair loops (results unchanged).
set_source_files_properties(src/packing_generator.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# The law's templates take lanes by value in functions compiled without AVX: GCC notes the ABI
# of such calls, but each of them is inlined into a kernel compiled with AVX (law_pass.cpp).
set_property(SOURCE src/law_pass.cpp APPEND PROPERTY COMPILE_OPTIONS -Wno-psabi)
