# check: the grid, the dense-grid verifier, contour areas and sampling. No Ipopt: the
# trainer's falsifier links this and nothing heavier than NLopt, whose local search on the
# faces of Omega polishes the sampled check's boundary minimum.
lyap_library(lyap_check grid/grid.cc grid/grid_verifier.cc grid/contour_area.cc
  grid/initial_states.cc grid/boundary_minimum.cc)
target_link_libraries(lyap_check PUBLIC lyap_core PRIVATE NLopt::nlopt)

# search: the Ipopt multistart verifier and the NLopt level-set bisection.
lyap_library(lyap_search search/ipopt_verifier.cc search/internal/closed_loop_nlp.cc
  search/level_set.cc)
target_link_libraries(lyap_search PUBLIC lyap_check PRIVATE PkgConfig::IPOPT NLopt::nlopt)

# sound: interval branch and bound, the boundary level, the local certificate.
lyap_library(lyap_sound sound/structured_sup.cc sound/sound_verifier.cc sound/boundary_level.cc
  sound/local_certificate.cc sound/sound_certificate.cc)
target_link_libraries(lyap_sound PUBLIC lyap_core)

# simulate: CVODE closed-loop trajectories.
lyap_library(lyap_simulate simulate/simulator.cc simulate/horizon.cc)
target_link_libraries(lyap_simulate PUBLIC lyap_core PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial
  SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)

# report: the files verifier results are written as and read back from (certificate.json,
# sound certificates and box lists, simulation.json and trajectories.csv).
lyap_library(lyap_report report/certificate_json.cc report/certified_region.cc
  report/sound_files.cc report/simulation_files.cc)
target_link_libraries(lyap_report PUBLIC lyap_check lyap_search lyap_sound lyap_simulate)

# verify: every verifier, and a saved model verified and simulated as `lyap verify` and
# `lyap simulate` do it.
lyap_library(lyap_verify verify_model.cc simulate_model.cc refute_region.cc)
target_link_libraries(lyap_verify PUBLIC lyap_check lyap_search lyap_sound lyap_simulate
  lyap_report)
