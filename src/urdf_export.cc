#include "rtwin/src/urdf_export.h"

#include <memory>

#include <tinyxml.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include "rtwin/src/base/csv.h"

namespace rtw {
namespace {

// Table 2.1 of the thesis: yaw 300 N mm at 360 deg/s, roll 100 N mm at
// 540 deg/s. The port joints are passive (no effort).
constexpr double kYawEffort = 0.3, kYawSpeed = 2.0 * kPi;
constexpr double kRollEffort = 0.1, kRollSpeed = 3.0 * kPi;

urdf::LinkSharedPtr AddLink(urdf::ModelInterface* model, const std::string& name,
                            double mass) {
  auto link = std::make_shared<urdf::Link>();
  link->name = name;
  if (mass > 0) {
    // A small nominal inertia so that dynamics-aware parsers accept the chain;
    // the twin's MJCF carries the real mass properties.
    auto inertial = std::make_shared<urdf::Inertial>();
    inertial->mass = mass;
    inertial->ixx = inertial->iyy = inertial->izz = 1e-6;
    link->inertial = inertial;
  }
  model->links_[name] = link;
  return link;
}

void AddJoint(urdf::ModelInterface* model, const std::string& name, int type,
              const std::string& parent, const std::string& child,
              const urdf::Vector3& axis, const urdf::Vector3& origin,
              const Range& limits, double effort, double velocity) {
  auto joint = std::make_shared<urdf::Joint>();
  joint->name = name;
  joint->type = static_cast<decltype(joint->type)>(type);
  joint->parent_link_name = parent;
  joint->child_link_name = child;
  joint->axis = axis;
  joint->parent_to_joint_origin_transform.position = origin;
  if (type != urdf::Joint::FIXED) {
    auto lim = std::make_shared<urdf::JointLimits>();
    lim->lower = limits.lo;
    lim->upper = limits.hi;
    lim->effort = effort;
    lim->velocity = velocity;
    joint->limits = lim;
  }
  model->joints_[name] = joint;
  auto& p = model->links_.at(parent);
  auto& c = model->links_.at(child);
  c->parent_joint = joint;
  c->setParent(p);
  p->child_joints.push_back(joint);
  p->child_links.push_back(c);
}

}  // namespace

std::string MillirobotUrdf(const SlaveGeometry& g) {
  urdf::ModelInterface model;
  model.name_ = "rtw_millirobot_serial_equivalent";
  AddLink(&model, "fulcrum", 0);
  AddLink(&model, "port_x", 0.001);
  AddLink(&model, "port_y", 0.001);
  auto shaft = AddLink(&model, "shaft", 0.05);
  AddLink(&model, "wrist_base", 0.01);
  AddLink(&model, "yaw_link", 0.01);
  AddLink(&model, "wrist_center", 0.01);
  AddLink(&model, "tool_tip", 0);
  model.root_link_ = model.links_.at("fulcrum");

  // The 15 mm shaft, from the wrist up to the holder (visual only).
  auto visual = std::make_shared<urdf::Visual>();
  auto cylinder = std::make_shared<urdf::Cylinder>();
  cylinder->radius = 0.0075;
  cylinder->length = g.d4;
  visual->geometry = cylinder;
  visual->origin.position = urdf::Vector3(0, 0, g.d4 / 2);
  shaft->visual = visual;
  shaft->visual_array.push_back(visual);

  const urdf::Vector3 o(0, 0, 0);
  const Range port{-kPi / 2, kPi / 2};
  using J = urdf::Joint;
  AddJoint(&model, "m1", J::REVOLUTE, "fulcrum", "port_x", {1, 0, 0}, o, port, 0, 1);
  AddJoint(&model, "m2", J::REVOLUTE, "port_x", "port_y", {0, 1, 0}, o, port, 0, 1);
  AddJoint(&model, "m3", J::REVOLUTE, "port_y", "shaft", {0, 0, -1}, o,
           g.t6_limits, 0, 1);
  AddJoint(&model, "m4", J::PRISMATIC, "shaft", "wrist_base", {0, 0, -1}, o,
           Range{0.0, g.d4}, 0, 0.5);
  AddJoint(&model, "m5", J::REVOLUTE, "wrist_base", "yaw_link", {1, 0, 0}, o,
           g.m5_limits, kYawEffort, kYawSpeed);
  AddJoint(&model, "m6", J::REVOLUTE, "yaw_link", "wrist_center", {0, 0, -1}, o,
           g.m6_limits, kRollEffort, kRollSpeed);
  AddJoint(&model, "tool_tip_fixed", J::FIXED, "wrist_center", "tool_tip",
           {0, 0, 1}, urdf::Vector3(0, 0, -g.wrist_to_tip), Range{}, 0, 0);

  std::unique_ptr<TiXmlDocument> doc(urdf::exportURDF(model));
  TiXmlPrinter printer;
  printer.SetIndent("  ");
  doc->Accept(&printer);
  return std::string("<?xml version=\"1.0\"?>\n") +
         "<!-- rtwin: 6-DOF serial equivalent of the RTW millirobot. Units: m, "
         "rad, kg. Root frame: fulcrum F; wrist_center is E; tool_tip is T. -->\n" +
         printer.CStr();
}

void WriteMillirobotUrdf(const SlaveGeometry& geometry, const std::string& path) {
  AtomicFile file(path, nullptr);  // URDF
  file.stream() << MillirobotUrdf(geometry);
  file.Commit();
}

}  // namespace rtw
