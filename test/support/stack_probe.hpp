// What every whole-stack rostest watches: the simulator's truth about slip, tip-over and
// collisions, counted from the first message on. Subscribes on construction; the caller
// spins (ros::spinOnce or an AsyncSpinner). Counts are read under a lock, so a test may
// read them from its own thread while the spinner writes.
#pragma once

#include <kiwi_controller/TipOver.h>
#include <kiwi_controller/WheelSlip.h>
#include <ros/ros.h>
#include <std_msgs/Bool.h>

#include <mutex>
#include <string>

namespace kiwi_test {

class StackProbe {
 public:
  struct Counts {
    int slip_messages = 0;       ///< sim/wheel_slip messages received
    int slipping_samples = 0;    ///< of those, with at least one wheel slipping
    int tip_over_messages = 0;   ///< sim/tip_over messages (each one is a tip-over)
    int collision_messages = 0;  ///< sim/collision messages received (kiwi_world_sim)
    int collisions = 0;          ///< of those, true
  };

  explicit StackProbe(ros::NodeHandle& nh) {
    slip_sub_ = nh.subscribe<kiwi_controller::WheelSlip>("sim/wheel_slip", 200,
        [this](const kiwi_controller::WheelSlip::ConstPtr& m) {
          bool any = false;
          for (bool s : m->slipping) any = any || s;
          std::lock_guard<std::mutex> lock(mutex_);
          ++counts_.slip_messages;
          counts_.slipping_samples += any ? 1 : 0;
        });
    tip_sub_ = nh.subscribe<kiwi_controller::TipOver>("sim/tip_over", 10,
        [this](const kiwi_controller::TipOver::ConstPtr&) {
          std::lock_guard<std::mutex> lock(mutex_);
          ++counts_.tip_over_messages;
        });
    collision_sub_ = nh.subscribe<std_msgs::Bool>("sim/collision", 20, [this](const std_msgs::Bool::ConstPtr& m) {
      std::lock_guard<std::mutex> lock(mutex_);
      ++counts_.collision_messages;
      counts_.collisions += m->data ? 1 : 0;
    });
  }

  Counts counts() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return counts_;
  }

  /// "N slip msgs (N slipping), N tip-overs, N collision msgs (N true)" for the test's log.
  std::string describe() const {
    const Counts c = counts();
    return std::to_string(c.slip_messages) + " slip msgs (" + std::to_string(c.slipping_samples) + " slipping), " +
           std::to_string(c.tip_over_messages) + " tip-overs, " + std::to_string(c.collision_messages) +
           " collision msgs (" + std::to_string(c.collisions) + " true)";
  }

 private:
  mutable std::mutex mutex_;
  Counts counts_;
  ros::Subscriber slip_sub_, tip_sub_, collision_sub_;
};

}  // namespace kiwi_test
