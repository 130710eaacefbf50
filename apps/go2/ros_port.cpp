// Built as C++17: ROS 1 message headers do not compile as C++20.
#include "ros_port.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/Odometry.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Bool.h>
#include <std_msgs/String.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/static_transform_broadcaster.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <visualization_msgs/MarkerArray.h>

#include <cstring>

namespace travexplorer::go2 {
namespace {

PortImage to_port(const sensor_msgs::Image& m) {
  PortImage p;
  p.stamp_s = m.header.stamp.toSec();
  p.encoding = m.encoding;
  p.width = m.width;
  p.height = m.height;
  p.step = m.step;
  p.big_endian = m.is_bigendian != 0;
  p.data = m.data.data();
  p.size = m.data.size();
  return p;
}

PortJointState to_port(const sensor_msgs::JointState& m) {
  PortJointState j;
  j.stamp_s = m.header.stamp.toSec();
  j.names = m.name;
  j.positions = m.position;
  return j;
}

geometry_msgs::Transform to_msg(const PortPose& p) {
  geometry_msgs::Transform t;
  t.translation.x = p.p[0];
  t.translation.y = p.p[1];
  t.translation.z = p.p[2];
  t.rotation.w = p.q_wxyz[0];
  t.rotation.x = p.q_wxyz[1];
  t.rotation.y = p.q_wxyz[2];
  t.rotation.z = p.q_wxyz[3];
  return t;
}

geometry_msgs::TransformStamped stamped(const PortPose& p, const std::string& parent, const std::string& child,
                                        const ros::Time& t) {
  geometry_msgs::TransformStamped m;
  m.header.stamp = t;
  m.header.frame_id = parent;
  m.child_frame_id = child;
  m.transform = to_msg(p);
  return m;
}

class RunnerPortImpl final : public RunnerPort {
 public:
  RunnerPortImpl(const RunnerTopics& t, RunnerCallbacks cb) : cb_(std::move(cb)), listener_(buffer_) {
    const TopicsConfig& n = t.names;
    subs_.push_back(nh_.subscribe<sensor_msgs::Image>(n.color, 2, [this](const sensor_msgs::ImageConstPtr& m) {
      if (cb_.color) cb_.color(to_port(*m));
    }));
    subs_.push_back(nh_.subscribe<sensor_msgs::Image>(n.depth, 2, [this](const sensor_msgs::ImageConstPtr& m) {
      if (cb_.depth) cb_.depth(to_port(*m));
    }));
    subs_.push_back(
        nh_.subscribe<sensor_msgs::CameraInfo>(n.camera_info, 2, [this](const sensor_msgs::CameraInfoConstPtr& m) {
          PortCameraInfo i;
          i.stamp_s = m->header.stamp.toSec();
          i.width = m->width;
          i.height = m->height;
          for (int k = 0; k < 9; ++k) i.K[size_t(k)] = m->K[size_t(k)];
          if (cb_.camera_info) cb_.camera_info(i);
        }));
    subs_.push_back(nh_.subscribe<nav_msgs::Odometry>(n.odometry, 20, [this](const nav_msgs::OdometryConstPtr& m) {
      PortPose p;
      p.stamp_s = m->header.stamp.toSec();
      p.p = {m->pose.pose.position.x, m->pose.pose.position.y, m->pose.pose.position.z};
      const auto& q = m->pose.pose.orientation;
      p.q_wxyz = {q.w, q.x, q.y, q.z};
      if (cb_.odometry) cb_.odometry(p);
    }));
    subs_.push_back(
        nh_.subscribe<sensor_msgs::JointState>(n.pan_tilt_state, 10, [this](const sensor_msgs::JointStateConstPtr& m) {
          if (cb_.joints) cb_.joints(to_port(*m));
        }));
    subs_.push_back(nh_.subscribe<std_msgs::Bool>(n.estop, 10, [this](const std_msgs::BoolConstPtr& m) {
      if (cb_.estop) cb_.estop(m->data);
    }));
    if (t.sim_inputs) {
      subs_.push_back(
          nh_.subscribe<sensor_msgs::Image>(n.sim_instance_ids, 2, [this](const sensor_msgs::ImageConstPtr& m) {
            if (cb_.instance_ids) cb_.instance_ids(to_port(*m));
          }));
      subs_.push_back(nh_.subscribe<std_msgs::String>(n.sim_instances, 1, [this](const std_msgs::StringConstPtr& m) {
        if (cb_.sim_instances) cb_.sim_instances(m->data);
      }));
    }
    if (t.cmd_vel_out) cmd_ = nh_.advertise<geometry_msgs::Twist>(n.cmd_vel, 10);
    pan_tilt_ = nh_.advertise<sensor_msgs::JointState>(n.pan_tilt_command, 10, true);
    status_ = nh_.advertise<std_msgs::String>(n.status, 10, true);
    markers_ = nh_.advertise<visualization_msgs::MarkerArray>(n.markers, 1, true);
    if (t.lockstep) ack_ = nh_.advertise<std_msgs::String>(n.sim_lockstep_ack, 10);
    spinner_.start();
  }
  ~RunnerPortImpl() override { spinner_.stop(); }

  void publish_cmd_vel(double vx, double vy, double wz) override {
    geometry_msgs::Twist m;
    m.linear.x = vx;
    m.linear.y = vy;
    m.angular.z = wz;
    cmd_.publish(m);
  }
  void publish_pan_tilt(const std::string& pan, const std::string& tilt, double pan_rad, double tilt_rad,
                        double rate) override {
    sensor_msgs::JointState js;
    js.header.stamp = ros::Time::now();
    js.name = {pan, tilt};
    js.position = {pan_rad, tilt_rad};
    js.velocity = {rate, rate};
    pan_tilt_.publish(js);
  }
  void publish_status(const std::string& json) override {
    std_msgs::String s;
    s.data = json;
    status_.publish(s);
  }
  void publish_markers(const std::string& frame, double stamp_s, const std::vector<PortMarker>& in) override {
    visualization_msgs::MarkerArray out;
    out.markers.reserve(in.size());
    for (const PortMarker& p : in) {
      visualization_msgs::Marker m;
      m.header.frame_id = frame;
      m.header.stamp = ros::Time(stamp_s);
      m.ns = p.ns;
      m.id = p.id;
      m.type = p.type;
      m.action = p.action;
      m.pose.position.x = p.position[0];
      m.pose.position.y = p.position[1];
      m.pose.position.z = p.position[2];
      m.pose.orientation.w = 1.0;
      m.scale.x = p.scale[0];
      m.scale.y = p.scale[1];
      m.scale.z = p.scale[2];
      m.color.r = p.rgba[0];
      m.color.g = p.rgba[1];
      m.color.b = p.rgba[2];
      m.color.a = p.rgba[3];
      m.points.resize(p.points.size());
      for (size_t i = 0; i < p.points.size(); ++i) {
        m.points[i].x = p.points[i][0];
        m.points[i].y = p.points[i][1];
        m.points[i].z = p.points[i][2];
      }
      m.colors.resize(p.colors.size());
      for (size_t i = 0; i < p.colors.size(); ++i) {
        m.colors[i].r = p.colors[i][0];
        m.colors[i].g = p.colors[i][1];
        m.colors[i].b = p.colors[i][2];
        m.colors[i].a = p.colors[i][3];
      }
      m.text = p.text;
      out.markers.push_back(std::move(m));
    }
    markers_.publish(out);
  }
  void publish_lockstep_ack(const std::string& json) override {
    std_msgs::String s;
    s.data = json;
    ack_.publish(s);
  }
  PortTransform lookup(const std::string& target, const std::string& source, double stamp_s,
                       double timeout_s) override {
    PortTransform r;
    try {
      const auto t = buffer_.lookupTransform(target, source, ros::Time(stamp_s), ros::Duration(timeout_s));
      r.ok = true;
      r.pose.stamp_s = t.header.stamp.toSec();
      r.pose.p = {t.transform.translation.x, t.transform.translation.y, t.transform.translation.z};
      r.pose.q_wxyz = {t.transform.rotation.w, t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z};
    } catch (const tf2::TransformException& e) {
      r.error = e.what();
    }
    return r;
  }

 private:
  RunnerCallbacks cb_;
  ros::NodeHandle nh_;
  tf2_ros::Buffer buffer_;
  tf2_ros::TransformListener listener_;
  std::vector<ros::Subscriber> subs_;
  ros::Publisher cmd_, pan_tilt_, status_, markers_, ack_;
  ros::AsyncSpinner spinner_{2};
};

class BridgePortImpl final : public BridgePort {
 public:
  explicit BridgePortImpl(BridgeCallbacks cb) : cb_(std::move(cb)) {
    const TopicsConfig n;  // the robot's topics: the runner's default names
    rgb_ = nh_.advertise<sensor_msgs::Image>(n.color, 2);
    depth_ = nh_.advertise<sensor_msgs::Image>(n.depth, 2);
    info_ = nh_.advertise<sensor_msgs::CameraInfo>(n.camera_info, 2);
    dinfo_ = nh_.advertise<sensor_msgs::CameraInfo>("camera/aligned_depth_to_color/camera_info", 2);
    odom_ = nh_.advertise<nav_msgs::Odometry>(n.odometry, 20);
    joint_ = nh_.advertise<sensor_msgs::JointState>(n.pan_tilt_state, 20);
    ids_ = nh_.advertise<sensor_msgs::Image>(n.sim_instance_ids, 2);
    inst_ = nh_.advertise<std_msgs::String>(n.sim_instances, 1, true);
    gt_ = nh_.advertise<std_msgs::String>("/sim/ground_truth", 10, true);
    clock_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
    subs_.push_back(nh_.subscribe<geometry_msgs::Twist>(n.cmd_vel, 10, [this](const geometry_msgs::TwistConstPtr& m) {
      if (cb_.cmd_vel) cb_.cmd_vel(m->linear.x, m->angular.z);
    }));
    subs_.push_back(nh_.subscribe<sensor_msgs::JointState>(n.pan_tilt_command, 10,
                                                           [this](const sensor_msgs::JointStateConstPtr& m) {
                                                             if (cb_.pan_tilt_command)
                                                               cb_.pan_tilt_command(to_port(*m));
                                                           }));
    subs_.push_back(nh_.subscribe<std_msgs::Bool>("/sim/pause_odometry", 10, [this](const std_msgs::BoolConstPtr& m) {
      if (cb_.pause_odometry) cb_.pause_odometry(m->data);
    }));
    subs_.push_back(nh_.subscribe<std_msgs::String>(n.sim_lockstep_ack, 10, [this](const std_msgs::StringConstPtr& m) {
      if (cb_.lockstep_ack) cb_.lockstep_ack(m->data);
    }));
    spinner_.start();
  }
  ~BridgePortImpl() override { spinner_.stop(); }

  void publish_frame(const BridgeFrame& f) override {
    const ros::Time t(f.stamp_s);
    auto fill = [&](sensor_msgs::Image& m, const char* enc, uint32_t bpp, const void* data) {
      m.header.stamp = t;
      m.header.frame_id = "camera_color_optical_frame";
      m.width = f.width;
      m.height = f.height;
      m.encoding = enc;
      m.is_bigendian = 0;
      m.step = f.width * bpp;
      m.data.resize(size_t(m.step) * f.height);
      std::memcpy(m.data.data(), data, m.data.size());
    };
    sensor_msgs::CameraInfo info;
    info.header.stamp = t;
    info.header.frame_id = "camera_color_optical_frame";
    info.width = f.width;
    info.height = f.height;
    info.distortion_model = "plumb_bob";
    info.D = {0, 0, 0, 0, 0};
    const auto& k = f.fx_fy_cx_cy;
    info.K = {k[0], 0, k[2], 0, k[1], k[3], 0, 0, 1};
    info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    info.P = {k[0], 0, k[2], 0, 0, k[1], k[3], 0, 0, 0, 1, 0};
    info_.publish(info);
    dinfo_.publish(info);
    sensor_msgs::Image rgb, depth, ids;
    fill(rgb, "rgb8", 3, f.rgb);
    rgb_.publish(rgb);
    if (f.instance) {
      fill(ids, "32SC1", 4, f.instance);
      ids_.publish(ids);
    }
    fill(depth, "16UC1", 2, f.depth_mm);
    depth_.publish(depth);
  }
  void publish_state(double stamp_s, const PortPose& T, double vx, double wz, const std::array<double, 3>& mount,
                     double tilt) override {
    const ros::Time t(stamp_s);
    nav_msgs::Odometry o;
    o.header.stamp = t;
    o.header.frame_id = "camera_init";
    o.child_frame_id = "body";
    o.pose.pose.position.x = T.p[0];
    o.pose.pose.position.y = T.p[1];
    o.pose.pose.position.z = T.p[2];
    o.pose.pose.orientation.w = T.q_wxyz[0];
    o.pose.pose.orientation.x = T.q_wxyz[1];
    o.pose.pose.orientation.y = T.q_wxyz[2];
    o.pose.pose.orientation.z = T.q_wxyz[3];
    o.twist.twist.linear.x = vx;
    o.twist.twist.angular.z = wz;
    odom_.publish(o);
    PortPose pan;
    pan.p = mount;
    PortPose tl;  // rotation about +y by the tilt (positive looks down)
    tl.q_wxyz = {std::cos(0.5 * tilt), 0.0, std::sin(0.5 * tilt), 0.0};
    tf_.sendTransform(std::vector<geometry_msgs::TransformStamped>{stamped(T, "camera_init", "body", t),
                                                                   stamped(pan, "body", "pan_link", t),
                                                                   stamped(tl, "pan_link", "tilt_link", t)});
    sensor_msgs::JointState js;
    js.header.stamp = t;
    js.name = {"pan_joint", "tilt_joint"};
    js.position = {0.0, tilt};
    joint_.publish(js);
  }
  void publish_static_optical() override {
    PortPose p;  // optical x = -y_link, y = -z_link, z = x_link
    p.q_wxyz = {0.5, -0.5, 0.5, -0.5};
    static_tf_.sendTransform(stamped(p, "tilt_link", "camera_color_optical_frame", ros::Time::now()));
  }
  void publish_instances(const std::string& json) override {
    std_msgs::String s;
    s.data = json;
    inst_.publish(s);
  }
  void publish_ground_truth(const std::string& json) override {
    std_msgs::String s;
    s.data = json;
    gt_.publish(s);
  }
  void publish_clock(double t_s) override {
    rosgraph_msgs::Clock c;
    c.clock = ros::Time(t_s);
    clock_.publish(c);
  }

 private:
  BridgeCallbacks cb_;
  ros::NodeHandle nh_;
  ros::Publisher rgb_, depth_, info_, dinfo_, odom_, joint_, ids_, inst_, gt_, clock_;
  std::vector<ros::Subscriber> subs_;
  tf2_ros::TransformBroadcaster tf_;
  tf2_ros::StaticTransformBroadcaster static_tf_;
  ros::AsyncSpinner spinner_{1};
};

}  // namespace

void ros_init(int& argc, char** argv, const std::string& name) {
  ros::init(argc, argv, name, ros::init_options::NoSigintHandler);
}
bool ros_ok() { return ros::ok(); }
double ros_now_s() { return ros::Time::now().toSec(); }
void ros_log_info(const std::string& text) { ROS_INFO("%s", text.c_str()); }
void ros_log_warn(const std::string& text) { ROS_WARN("%s", text.c_str()); }
void ros_log_error(const std::string& text) { ROS_ERROR("%s", text.c_str()); }

std::unique_ptr<RunnerPort> RunnerPort::create(const RunnerTopics& topics, RunnerCallbacks callbacks) {
  return std::make_unique<RunnerPortImpl>(topics, std::move(callbacks));
}

std::unique_ptr<BridgePort> BridgePort::create(BridgeCallbacks callbacks) {
  return std::make_unique<BridgePortImpl>(std::move(callbacks));
}

}  // namespace travexplorer::go2
