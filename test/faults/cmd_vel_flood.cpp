// A cmd_vel flood for test/faults/node_restart_test.py and docs/faults.md: publishes
// geometry_msgs/Twist on cmd_vel at RATE_HZ (wall clock, absolute deadlines) until COUNT
// messages are out or MAX_S seconds have passed, then prints what it achieved and exits.
//   kiwi_test_cmd_vel_flood RATE_HZ COUNT MAX_S VX VY WZ
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>

#include <cstdio>
#include <cstdlib>
#include <ctime>

int main(int argc, char** argv) {
  ros::init(argc, argv, "cmd_vel_flood", ros::init_options::AnonymousName);
  if (argc != 7) {
    std::fprintf(stderr, "usage: kiwi_test_cmd_vel_flood RATE_HZ COUNT MAX_S VX VY WZ\n");
    return 2;
  }
  const double rate_hz = std::atof(argv[1]);
  const long count = std::atol(argv[2]);
  const double max_s = std::atof(argv[3]);
  if (!(rate_hz > 0 && rate_hz <= 1e6) || count <= 0 || !(max_s > 0 && max_s <= 60)) {
    std::fprintf(stderr, "kiwi_test_cmd_vel_flood: RATE_HZ in (0, 1e6], COUNT > 0, MAX_S in (0, 60]\n");
    return 2;
  }
  ros::NodeHandle nh;
  // A deep queue: the flood is measured at the subscriber, not lost in our own queue.
  ros::Publisher pub = nh.advertise<geometry_msgs::Twist>("cmd_vel", 20000);
  geometry_msgs::Twist msg;
  msg.linear.x = std::atof(argv[4]);
  msg.linear.y = std::atof(argv[5]);
  msg.angular.z = std::atof(argv[6]);
  // Wait (bounded) for the node's subscription, so the flood reaches it.
  const ros::WallTime connect_deadline = ros::WallTime::now() + ros::WallDuration(5.0);
  while (pub.getNumSubscribers() == 0 && ros::WallTime::now() < connect_deadline) ros::WallDuration(0.01).sleep();
  if (pub.getNumSubscribers() == 0) {
    std::fprintf(stderr, "kiwi_test_cmd_vel_flood: no subscriber on cmd_vel within 5 s\n");
    return 1;
  }
  const long period_ns = static_cast<long>(1e9 / rate_hz);
  timespec next;
  clock_gettime(CLOCK_MONOTONIC, &next);
  const ros::WallTime start = ros::WallTime::now();
  long sent = 0;
  for (; sent < count && (ros::WallTime::now() - start).toSec() < max_s; ++sent) {
    pub.publish(msg);
    next.tv_nsec += period_ns;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  const double elapsed_s = (ros::WallTime::now() - start).toSec();
  std::printf("published %ld in %.3f s (%.0f Hz)\n", sent, elapsed_s, sent / elapsed_s);
  std::fflush(stdout);
  ros::WallDuration(0.2).sleep();  // let the last messages leave the socket
  return 0;
}
