// The conformance checks of issue 19: what every backend of a plugin kind must do, whichever
// backend it is (`calfree conformance`, and through it calfree_add_conformance_test() for any
// author's plugin). Each check uses only the public methods of the plugin interfaces, so it
// holds for the built-in backends, the examples and plugins built against the installed SDK
// alike; none relies on one backend's internals. docs/plugin-guide.md ("Conformance") says what
// each check asks and why.
#pragma once

#include <calfree/engine/setup.hpp>

#include <string>
#include <vector>

namespace calfree::engine {

// One check's outcome: its name ("robot.move_by"), whether it held, and what was wrong (or, when
// it held, what was measured).
struct Check {
  std::string name;
  bool passed = false;
  std::string detail;
};

// The robot contract, on a robot made as a job makes it: home, state, move_by, advance (0, NaN
// and a step), set_goal, stop. Leaves the robot homed and stopped where it can.
std::vector<Check> check_robot(Robot& robot);

// The vision contract, on `vision` riding `robot` (homed first) with the config's rig: every
// observation's sightings are either visible at a finite pixel inside the image with a
// non-negative radius, or not visible with a reason; time does not run backwards. Where the
// robot has a simulated scene, the tip is seen where the rig projects it. `observations`
// observations, the robot moving a little between them.
std::vector<Check> check_vision(const Setup& setup, Robot& robot, Vision& vision,
                                int observations = 4);

// The learner contract, over `episodes` simulated episodes of `session` (its learner on its
// robot and vision; targets drawn as pretraining draws them where the robot has a scene): run()
// throws nothing but EpisodeStopped and returns consistent results (finite where it says
// success, samples with finite deviations and keys inside the grid). The samples of each episode
// are learnt before the next, so later episodes use a database.
std::vector<Check> check_learner(const Setup& setup, Session& session, int episodes = 3);

// All passed (an empty list too).
bool all_passed(const std::vector<Check>& checks);

}  // namespace calfree::engine
