#include "chain.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>

namespace calfree::bullet_pa10 {
namespace {

// urdfdom reports why it rejects a file only through console_bridge. This handler collects
// those messages for the thread that is parsing (so concurrent loads do not mix) and passes
// everything else on to the handler that was installed before.
thread_local std::string* t_capture = nullptr;

class CaptureHandler final : public console_bridge::OutputHandler {
 public:
  explicit CaptureHandler(console_bridge::OutputHandler* next) : next_(next) {}
  ~CaptureHandler() override {
    // Put the previous handler back when this library is unloaded.
    if (console_bridge::getOutputHandler() == this) console_bridge::useOutputHandler(next_);
  }
  void log(const std::string& text, console_bridge::LogLevel level, const char* file,
           int line) override {
    if (t_capture) {
      if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && t_capture->empty())
        *t_capture = text;  // the first error is the cause; later ones follow from it
      return;
    }
    if (next_) next_->log(text, level, file, line);
  }

 private:
  console_bridge::OutputHandler* next_;
};

void install_capture() {
  static std::once_flag once;
  std::call_once(once, [] {
    static CaptureHandler handler(console_bridge::getOutputHandler());
    console_bridge::useOutputHandler(&handler);
  });
}

Pose to_pose(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  Eigen::Quaterniond q(w, x, y, z);
  if (q.norm() < 1e-12) q = Eigen::Quaterniond::Identity();
  Pose out = Pose::Identity();
  out.linear() = q.normalized().toRotationMatrix();
  out.translation() = Vec3(p.position.x, p.position.y, p.position.z);
  return out;
}

double bounding_radius(const Primitive& p) {
  switch (p.kind) {
    case VisualShape::Kind::Box:
      return 0.5 * p.size.norm();
    case VisualShape::Kind::Cylinder:
      return std::hypot(p.size.x(), 0.5 * p.size.z());
    case VisualShape::Kind::Sphere:
      return p.size.x();
  }
  return p.size.norm();
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

class Builder {
 public:
  Builder(std::string source, const urdf::ModelInterface& model, std::string tip, std::string mount,
          const TipMarker& marker)
      : source_(std::move(source)),
        model_(model),
        tip_(std::move(tip)),
        mount_(std::move(mount)),
        marker_(marker) {}

  [[noreturn]] void fail(const std::string& why) const {
    throw ChainError("URDF '" + source_ + "': " + why);
  }

  Primitive primitive(const urdf::GeometrySharedPtr& g, const urdf::Pose& origin,
                      const Pose& in_body, const std::string& link, const char* what) const {
    if (!g) fail("link '" + link + "' has a " + what + " without geometry");
    Primitive p;
    p.origin = in_body * to_pose(origin);
    switch (g->type) {
      case urdf::Geometry::BOX: {
        const auto& d = static_cast<const urdf::Box&>(*g).dim;
        p.kind = VisualShape::Kind::Box;
        p.size = Vec3(d.x, d.y, d.z);
        break;
      }
      case urdf::Geometry::CYLINDER: {
        const auto& c = static_cast<const urdf::Cylinder&>(*g);
        p.kind = VisualShape::Kind::Cylinder;
        p.size = Vec3(c.radius, c.radius, c.length);
        break;
      }
      case urdf::Geometry::SPHERE: {
        const double r = static_cast<const urdf::Sphere&>(*g).radius;
        p.kind = VisualShape::Kind::Sphere;
        p.size = Vec3(r, r, r);
        break;
      }
      default:
        fail("link '" + link + "' has mesh " + what +
             " geometry; only box, cylinder and sphere are supported");
    }
    if (!(p.size.array() > 0).all() || !p.size.allFinite())
      fail("link '" + link + "' has a " + what + " shape of non-positive size");
    return p;
  }

  // Adds `link` and everything fixed to it to body `b`, at `in_body`. Returns the one movable
  // joint leaving this group of links (nullptr at the end of the chain).
  urdf::JointConstSharedPtr add_group(const urdf::LinkConstSharedPtr& link, int b,
                                      const Pose& in_body, std::vector<Body>& bodies,
                                      std::vector<std::pair<std::string, Frame>>& frames,
                                      Pose& moving_parent_pose) {
    Body& body = bodies[b];
    body.links.push_back(link->name);
    frames.push_back({link->name, Frame{b, in_body}});
    for (const auto& v : link->visual_array) {
      Primitive p = primitive(v->geometry, v->origin, in_body, link->name, "visual");
      if (v->material) {
        const auto& c = v->material->color;
        p.rgb = Eigen::Vector3f(c.r, c.g, c.b);
      }
      p.role = link->name;  // resolved to a role once the whole chain is known
      body.visuals.push_back(p);
    }
    for (const auto& c : link->collision_array) {
      Primitive p = primitive(c->geometry, c->origin, in_body, link->name, "collision");
      p.role = link->name;
      body.collisions.push_back(p);
    }
    if (link->inertial && link->inertial->mass > 0) {
      const auto& in = *link->inertial;
      const Pose frame = in_body * to_pose(in.origin);
      Eigen::Matrix3d I;
      I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
      add_mass(body, in.mass, frame.translation(), frame.linear() * I * frame.linear().transpose());
    } else if (link->inertial && link->inertial->mass < 0) {
      fail("link '" + link->name + "' has a negative mass");
    }

    urdf::JointConstSharedPtr moving;
    for (const auto& j : link->child_joints) {
      const urdf::LinkConstSharedPtr child = model_.getLink(j->child_link_name);
      switch (j->type) {
        case urdf::Joint::FIXED: {
          Pose parent_pose;
          auto m = add_group(child, b, in_body * to_pose(j->parent_to_joint_origin_transform),
                             bodies, frames, parent_pose);
          if (m) {
            if (moving)
              fail("the chain branches below link '" + link->name + "' (joints '" + moving->name +
                   "' and '" + m->name + "' both lead on); only serial chains are supported");
            moving = m;
            moving_parent_pose = parent_pose;
          }
          break;
        }
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS:
          if (moving)
            fail("the chain branches at link '" + link->name + "' (joints '" + moving->name +
                 "' and '" + j->name + "'); only serial chains are supported");
          moving = j;
          moving_parent_pose = in_body;
          break;
        default: {
          static const char* names[] = {"unknown",  "revolute", "continuous", "prismatic",
                                        "floating", "planar",   "fixed"};
          fail("joint '" + j->name + "' has type " + names[j->type] +
               "; only revolute, continuous and fixed joints are supported");
        }
      }
    }
    return moving;
  }

  static void add_mass(Body& body, double m, const Vec3& com, const Eigen::Matrix3d& I) {
    // parallel-axis theorem: combine about the joint centre of mass
    const double total = body.mass + m;
    const Vec3 c = (body.com * body.mass + com * m) / total;
    auto shift = [](double mass, const Vec3& d) {
      return Eigen::Matrix3d(mass *
                             (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose()));
    };
    body.inertia = body.inertia + shift(body.mass, body.com - c) + I + shift(m, com - c);
    body.mass = total;
    body.com = c;
  }

  void build(std::string& name, std::vector<Joint>& joints, std::vector<Body>& bodies, Frame& tip,
             Frame& mount) {
    name = model_.getName();
    const urdf::LinkConstSharedPtr root = model_.getRoot();
    if (!root) fail("has no root link");
    std::vector<std::pair<std::string, Frame>> frames;
    bodies.emplace_back();
    Pose parent_pose = Pose::Identity();
    urdf::JointConstSharedPtr j = add_group(root, 0, Pose::Identity(), bodies, frames, parent_pose);
    while (j) {
      Joint out;
      out.name = j->name;
      out.origin = parent_pose * to_pose(j->parent_to_joint_origin_transform);
      const Vec3 axis(j->axis.x, j->axis.y, j->axis.z);
      if (!(axis.norm() > 1e-9)) fail("joint '" + j->name + "' has a zero axis");
      out.axis = axis.normalized();
      if (!j->limits)
        fail("joint '" + j->name + "' has no <limit> (velocity and effort are needed)");
      const auto& lim = *j->limits;
      if (j->type == urdf::Joint::CONTINUOUS) {
        out.lower = -std::numeric_limits<double>::infinity();
        out.upper = std::numeric_limits<double>::infinity();
      } else {
        out.lower = lim.lower;
        out.upper = lim.upper;
        if (!(out.lower < out.upper))
          fail("joint '" + j->name + "' has lower limit " + fmt(lim.lower) +
               " not below upper limit " + fmt(lim.upper));
      }
      if (!(lim.velocity > 0))
        fail("joint '" + j->name + "' has velocity limit " + fmt(lim.velocity) +
             "; it must be positive");
      if (!(lim.effort > 0))
        fail("joint '" + j->name + "' has effort limit " + fmt(lim.effort) +
             "; it must be positive");
      out.velocity = lim.velocity;
      out.effort = lim.effort;
      joints.push_back(out);
      const int b = static_cast<int>(bodies.size());
      bodies.emplace_back();
      j = add_group(model_.getLink(j->child_link_name), b, Pose::Identity(), bodies, frames,
                    parent_pose);
    }
    if (joints.empty()) fail("has no revolute or continuous joint");

    auto find = [&](const std::string& link, const char* key) -> Frame {
      for (const auto& [n, f] : frames)
        if (n == link) return f;
      std::string names;
      for (const auto& [n, f] : frames) names += (names.empty() ? "" : ", ") + n;
      fail(std::string("has no link '") + link + "' (" + key + "); its links: " + names);
    };
    tip = find(tip_, "tip_link");
    mount = find(mount_, "mount_link");
    const int last = static_cast<int>(bodies.size()) - 1;
    if (tip.body != last)
      fail("tip link '" + tip_ + "' is not at the end of the chain (joint '" +
           joints[tip.body].name + "' lies beyond it)");
    for (int b = 1; b <= last; ++b)
      if (!(bodies[b].mass > 0))
        fail("link '" + bodies[b].links[0] + "' (moved by joint '" + joints[b - 1].name +
             "') has no mass; give it an <inertial>");
    for (int b = 1; b <= last; ++b) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(bodies[b].inertia);
      if (!(es.eigenvalues().minCoeff() > 0))
        fail("link '" + bodies[b].links[0] + "' has an inertia that is not positive definite");
    }
    for (auto& body : bodies)
      for (auto& v : body.visuals) {
        const std::string link = v.role;
        const bool tool = &body == &bodies.back() && link != body.links[0];
        v.role = link == tip_ ? "tip_marker" : tool ? "tool" : "link";
      }
    for (auto& body : bodies)
      for (auto& c : body.collisions) c.role.clear();

    tip.in_body = tip.in_body * Eigen::Translation3d(marker_.offset);
    auto& tip_visuals = bodies[tip.body].visuals;
    const bool own_marker = std::any_of(tip_visuals.begin(), tip_visuals.end(),
                                        [](const Primitive& v) { return v.role == "tip_marker"; });
    if (!own_marker) {
      // The vision backends look for a white sphere at the tip. This one is drawn only, not a
      // collision shape (the URDF's own shapes are what collides; a marker is small).
      Primitive m;
      m.kind = VisualShape::Kind::Sphere;
      m.size = Vec3::Constant(marker_.radius);
      m.origin = Pose(Eigen::Translation3d(tip.in_body.translation()));
      m.rgb = Eigen::Vector3f(1, 1, 1);
      m.role = "tip_marker";
      tip_visuals.push_back(m);
    }
  }

 private:
  std::string source_;
  const urdf::ModelInterface& model_;
  std::string tip_, mount_;
  TipMarker marker_;
};

}  // namespace

Chain Chain::from_file(const std::string& path, const std::string& tip_link,
                       const std::string& mount_link, const TipMarker& marker) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ChainError("cannot read URDF '" + path + "': " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  return from_string(text.str(), path, tip_link, mount_link, marker);
}

Chain Chain::from_string(const std::string& xml, const std::string& source,
                         const std::string& tip_link, const std::string& mount_link,
                         const TipMarker& marker) {
  {
    TiXmlDocument doc;
    doc.Parse(xml.c_str());
    if (doc.Error())
      throw ChainError("URDF '" + source + "' is not well-formed XML: line " +
                       std::to_string(doc.ErrorRow()) + ", column " +
                       std::to_string(doc.ErrorCol()) + ": " + doc.ErrorDesc());
  }
  install_capture();
  std::string why;
  t_capture = &why;
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    why = e.what();
  }
  t_capture = nullptr;
  if (!model)
    throw ChainError("URDF '" + source + "' is not a valid URDF: " +
                     (why.empty() ? std::string("rejected by urdfdom") : why));

  Chain c;
  Builder(source, *model, tip_link, mount_link, marker)
      .build(c.name_, c.joints_, c.bodies_, c.tip_, c.mount_);

  const int n = c.dof();
  c.coincident_.assign(n, false);
  for (int j = 0; j + 1 < n; ++j)
    c.coincident_[j] = c.joints_[j + 1].origin.translation().norm() < 1e-9;
  // reach: joint j's pivot is body j+1's origin; the path to body b's origin is at most the sum
  // of the joint offsets between them, whatever the joint angles.
  c.reach_.assign(n, 0.0);
  for (int j = 0; j < n; ++j) {
    double path = 0;
    for (int b = j + 1; b <= n; ++b) {
      if (b > j + 1) path += c.joints_[b - 1].origin.translation().norm();
      double extent = 0;
      for (const auto* list : {&c.bodies_[b].collisions, &c.bodies_[b].visuals})
        for (const auto& p : *list)
          extent = std::max(extent, p.origin.translation().norm() + bounding_radius(p));
      c.reach_[j] = std::max(c.reach_[j], path + extent);
    }
  }
  return c;
}

void Chain::body_poses(const Eigen::VectorXd& q, std::vector<Pose>& out) const {
  const int n = dof();
  out.resize(n + 1);
  out[0] = Pose::Identity();
  for (int j = 0; j < n; ++j)
    out[j + 1] = out[j] * joints_[j].origin * Eigen::AngleAxisd(q[j], joints_[j].axis);
}

Pose Chain::tip_pose(const Eigen::VectorXd& q) const {
  std::vector<Pose> bodies;
  body_poses(q, bodies);
  return frame_pose(bodies, tip_);
}

void Chain::tip_jacobian(const Eigen::VectorXd& q, std::vector<Pose>& bodies, Pose& tip,
                         Eigen::Matrix<double, 6, Eigen::Dynamic>& J) const {
  body_poses(q, bodies);
  tip = frame_pose(bodies, tip_);
  const int n = dof();
  J.resize(6, n);
  const Vec3 p = tip.translation();
  for (int j = 0; j < n; ++j) {
    const Vec3 z = bodies[j + 1].linear() * joints_[j].axis;
    J.block<3, 1>(0, j) = z.cross(p - bodies[j + 1].translation());
    J.block<3, 1>(3, j) = z;
  }
}

bool Chain::collision_exempt(int a, int b) const {
  if (a > b) std::swap(a, b);
  if (a == b || b == a + 1) return true;
  // bodies a and b are joined by joints a .. b-1; exempt if all their pivots coincide
  for (int j = a; j + 1 <= b - 1; ++j)
    if (!coincident_[j]) return false;
  return true;
}

}  // namespace calfree::bullet_pa10
