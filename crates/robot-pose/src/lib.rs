//! From an image grasp to a gripper pose in the robot's frame (the paper's eq. 4): camera
//! intrinsics and undistortion, depth at the grasp, hand-eye transforms, and the gripper pose.
