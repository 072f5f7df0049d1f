#pragma once
// A complete candidate certificate: the problem, the CLF and the controller.
#include <memory>
#include <string>

#include "core/clf/clf.h"
#include "core/control/closed_loop.h"
#include "core/control/controller.h"
#include "core/systems/problem.h"

namespace lyap {

struct Model {
  Problem problem;
  std::unique_ptr<Clf> clf;
  std::unique_ptr<Controller> controller;
  // Provenance: the method that produced the model (train/methods/methods.h; "unknown" for a
  // hand-written one) and the ball around s* that method leaves unchecked (0: none).
  std::string method = "unknown";
  double overlooked_radius = 0.0;
  // The outer radius of the disc the method's own criterion checks (NLC's and ULC's code:
  // overlooked_radius <= |s - s*| <= disc_outer_radius); 0: the method has no such criterion.
  double disc_outer_radius = 0.0;
  // The discrete-time decrease the method's own criterion checks (LSNNC's code): at every
  // point of the domain, V(s + step_dt s') - V(s) < -step_rate V(s); step_dt = 0: none.
  double step_dt = 0.0, step_rate = 0.0;

  Model() = default;
  Model(Problem p, std::unique_ptr<Clf> v, std::unique_ptr<Controller> u)
      : problem(std::move(p)), clf(std::move(v)), controller(std::move(u)) {}
  Model(const Model& other);
  Model& operator=(const Model& other);
  Model(Model&&) = default;
  Model& operator=(Model&&) = default;

  // The closed loop refers to this model's members: keep the model alive while it is used.
  ClosedLoop closed_loop() const { return ClosedLoop(problem, *clf, *controller); }
};

}  // namespace lyap
