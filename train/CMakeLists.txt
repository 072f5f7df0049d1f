# train: losses, Adam, the training loops and the baseline methods. Links the grid check (the
# counterexample falsifier) and NLopt (the volume quadratic's search), no solver.
lyap_library(lyap_train optim/adam.cc
  losses/clf_loss.cc losses/volume_quadratic.cc losses/block_powers.cc losses/clf_ellipsoid.cc losses/nlc_loss.cc losses/lsnnc_loss.cc losses/lsnnc_pretraining.cc
  loop/trainer_options.cc loop/initial_controller.cc loop/trainer.cc loop/counterexamples.cc loop/baseline_loop.cc
  methods/methods.cc methods/problem_defaults.cc methods/lqr_baseline.cc methods/nlc_trainer.cc methods/lsnnc.cc
  dynamics/dynamics_fit.cc)
target_link_libraries(lyap_train PUBLIC lyap_check PRIVATE NLopt::nlopt)

# pipeline: the main job as a library function (train, then certify with the grid and the sound
# verifier, and write the outputs): the one place training meets the solver-backed verifiers.
lyap_library(lyap_pipeline train_and_certify.cc)
target_link_libraries(lyap_pipeline PUBLIC lyap_train lyap_verify)
