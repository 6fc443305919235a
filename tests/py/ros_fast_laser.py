"""A robot whose laser runs at a high rate, for the bridge's tests, with
Debian's rospy (nothing of pico's): it takes one scan and one odometry
message from whatever publishes /pico/laser and /pico/odom now (the
simulated PICO), prints `captured`, waits for a line on stdin (the test
stops the simulator meanwhile), then publishes that scan and odometry,
freshly stamped, at RATE Hz for SECONDS, and prints the rate it reached.

Usage: /usr/bin/python3 ros_fast_laser.py RATE SECONDS
"""

import sys
import time

import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import LaserScan


def main():
    rate, seconds = float(sys.argv[1]), float(sys.argv[2])
    rospy.init_node("fast_laser", anonymous=True, disable_signals=True)
    scan = rospy.wait_for_message("/pico/laser", LaserScan, timeout=60)
    odom = rospy.wait_for_message("/pico/odom", Odometry, timeout=60)
    print("captured", flush=True)
    sys.stdin.readline()
    lasers = rospy.Publisher("/pico/laser", LaserScan, queue_size=64)
    odoms = rospy.Publisher("/pico/odom", Odometry, queue_size=64)
    time.sleep(2.0)  # the bridge connects to the new publishers
    period = 1.0 / rate
    t0 = time.monotonic()
    n = 0
    while time.monotonic() - t0 < seconds:
        now = rospy.Time.now()
        odom.header.stamp = now
        scan.header.stamp = now
        odoms.publish(odom)
        lasers.publish(scan)
        n += 1
        wait = t0 + n * period - time.monotonic()
        if wait > 0:
            time.sleep(wait)
    print("rate %.1f" % (n / (time.monotonic() - t0)), flush=True)


if __name__ == "__main__":
    main()
