cmake_minimum_required(VERSION 3.8)
project(pursuit_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
# WorldState's header.
find_package(std_msgs REQUIRED)

# Keep this list equal to msg/*.msg: the Rust drift test checks it.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AgentPose.msg"
  "msg/Coalition.msg"
  "msg/CoalitionAssignment.msg"
  "msg/CoalitionInquiry.msg"
  "msg/CoalitionOutcome.msg"
  "msg/EpisodeResult.msg"
  "msg/EvaderSighting.msg"
  "msg/EvaderStatus.msg"
  "msg/GridCell.msg"
  "msg/Hello.msg"
  "msg/InquiryResponse.msg"
  "msg/Move.msg"
  "msg/PayoffMap.msg"
  "msg/PursuerOutcome.msg"
  "msg/RejectionCount.msg"
  "msg/RejectionCounts.msg"
  "msg/WorldState.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime std_msgs)
ament_package()
