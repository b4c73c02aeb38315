#include "world.hpp"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/CollisionDispatch/btDefaultCollisionConfiguration.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btCylinderShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace calfree::bullet_pa10 {
namespace {

// Collision groups: the floor and table, the robot's base, its moving links, the target ball.
constexpr int kGroupEnv = 1 << 0;
constexpr int kGroupBase = 1 << 1;
constexpr int kGroupArm = 1 << 2;
constexpr int kGroupTarget = 1 << 3;

btTransform to_bt(const Pose& p) {
  const auto& r = p.linear();
  btMatrix3x3 m(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2));
  const auto& t = p.translation();
  return btTransform(m, btVector3(t.x(), t.y(), t.z()));
}

btVector3 to_bt(const Vec3& v) { return btVector3(v.x(), v.y(), v.z()); }

btQuaternion to_bt_quat(const Eigen::Matrix3d& r) {
  const Eigen::Quaterniond q(r);
  return btQuaternion(q.x(), q.y(), q.z(), q.w());
}

// Owns every shape of one world.
struct Shapes {
  std::vector<std::unique_ptr<btCollisionShape>> owned;

  btCollisionShape* primitive(const Primitive& p, double margin) {
    std::unique_ptr<btConvexInternalShape> s;
    switch (p.kind) {
      case VisualShape::Kind::Box:
        s = std::make_unique<btBoxShape>(to_bt(Vec3(0.5 * p.size)));
        break;
      case VisualShape::Kind::Cylinder:
        s = std::make_unique<btCylinderShapeZ>(btVector3(p.size.x(), p.size.x(), 0.5 * p.size.z()));
        break;
      case VisualShape::Kind::Sphere:
        owned.push_back(std::make_unique<btSphereShape>(p.size.x()));
        return owned.back().get();
    }
    // a margin inside the outer size, never more than a third of the thinnest half extent
    const double half = 0.5 * std::min(p.size.minCoeff(), 2 * p.size.x());
    s->setMargin(static_cast<btScalar>(std::min(margin, half / 3)));
    owned.push_back(std::move(s));
    return owned.back().get();
  }

  // The collision primitives of a body as one compound, in the frame `frame` (given in the
  // body frame). nullptr when the body has no collision geometry.
  btCollisionShape* compound(const Body& body, const Pose& frame, double margin) {
    if (body.collisions.empty()) return nullptr;
    auto c = std::make_unique<btCompoundShape>(false, static_cast<int>(body.collisions.size()));
    const Pose inv = frame.inverse();
    for (const auto& p : body.collisions)
      c->addChildShape(to_bt(inv * p.origin), primitive(p, margin));
    owned.push_back(std::move(c));
    return owned.back().get();
  }

  btCollisionShape* box(const Box3& b) {
    owned.push_back(std::make_unique<btBoxShape>(to_bt(Vec3(0.5 * (b.max - b.min)))));
    return owned.back().get();
  }
};

Box3 floor_box() { return {Vec3(-5, -5, -0.05), Vec3(5, 5, 0)}; }
Pose box_pose(const Box3& b) { return Pose(Eigen::Translation3d(0.5 * (b.min + b.max))); }

// The floor and, when the options have one, the table: static boxes in either kind of world,
// colliding with the arm only with world_collision.
void add_environment(btCollisionWorld& world, Shapes& shapes, const WorldOptions& o,
                     btCollisionObject& floor, btCollisionObject& table) {
  const int env_mask = o.world_collision ? kGroupArm : 0;
  auto add = [&](btCollisionObject& obj, const Box3& box, int index) {
    obj.setCollisionShape(shapes.box(box));
    obj.setWorldTransform(to_bt(box_pose(box)));
    obj.setUserIndex(index);
    obj.setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
    world.addCollisionObject(&obj, kGroupEnv, env_mask);
  };
  add(floor, floor_box(), kFloor);
  if (o.table) add(table, o.table_box, kTable);
}

// Reads the contact pairs of a dispatcher: points deeper than `tolerance`.
void collect(btDispatcher& d, double tolerance, std::vector<ContactPair>& out) {
  out.clear();
  const int n = d.getNumManifolds();
  for (int i = 0; i < n; ++i) {
    const btPersistentManifold* m = d.getManifoldByIndexInternal(i);
    bool touching = false;
    for (int k = 0; k < m->getNumContacts() && !touching; ++k)
      touching = m->getContactPoint(k).getDistance() < -tolerance;
    if (!touching) continue;
    int a = m->getBody0()->getUserIndex(), b = m->getBody1()->getUserIndex();
    if (a > b) std::swap(a, b);
    out.emplace_back(a, b);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

// A capsule (segment a-b, radius r) holding a collision primitive, in its body's frame.
struct Capsule {
  Vec3 a = Vec3::Zero(), b = Vec3::Zero();
  double r = 0;
};

Capsule bounding_capsule(const Primitive& p) {
  Capsule c;
  Vec3 half = Vec3::Zero();  // along the primitive's own axes
  switch (p.kind) {
    case VisualShape::Kind::Sphere:
      c.r = p.size.x();
      break;
    case VisualShape::Kind::Cylinder:
      half.z() = 0.5 * p.size.z();
      c.r = p.size.x();
      break;
    case VisualShape::Kind::Box: {
      // along the longest axis, wide enough for the cross-section's corners
      int k = 0;
      p.size.maxCoeff(&k);
      half[k] = 0.5 * p.size[k];
      c.r = 0.5 * std::hypot(p.size[(k + 1) % 3], p.size[(k + 2) % 3]);
      break;
    }
  }
  c.a = p.origin * (-half);
  c.b = p.origin * half;
  return c;
}

// An oriented box holding a collision primitive: centre, axes (columns), half extents.
struct Obb {
  Vec3 c = Vec3::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Vec3 half = Vec3::Zero();
};

Obb bounding_box(const Primitive& p) {
  Obb o;
  o.c = p.origin.translation();
  o.axes = p.origin.linear();
  switch (p.kind) {
    case VisualShape::Kind::Sphere:
      o.half = Vec3::Constant(p.size.x());
      break;
    case VisualShape::Kind::Cylinder:
      o.half = Vec3(p.size.x(), p.size.x(), 0.5 * p.size.z());
      break;
    case VisualShape::Kind::Box:
      o.half = 0.5 * p.size;
      break;
  }
  return o;
}

// A lower bound of the distance between two oriented boxes: the largest gap between their
// shadows on the face normals of both and on the line through the centres.
double box_gap(const Obb& x, const Obb& y) {
  const Vec3 t = y.c - x.c;
  auto gap = [&](const Vec3& l) {
    return std::abs(t.dot(l)) - (x.axes.transpose() * l).cwiseAbs().dot(x.half) -
           (y.axes.transpose() * l).cwiseAbs().dot(y.half);
  };
  double g = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 3; ++i) g = std::max({g, gap(x.axes.col(i)), gap(y.axes.col(i))});
  const double n = t.norm();
  if (n > 1e-12) g = std::max(g, gap(t / n));
  return g;
}

// Distance between segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection 5.1.9).
double segment_distance(const Vec3& p1, const Vec3& q1, const Vec3& p2, const Vec3& q2) {
  constexpr double eps = 1e-18;
  const Vec3 d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  if (a <= eps && e <= eps) return r.norm();
  if (a <= eps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= eps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > eps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).norm();
}

// Distance between the box of segment a-b and the axis-aligned box (min, max): a lower bound of
// the segment's distance to the box.
double box_distance(const Vec3& a, const Vec3& b, const Box3& box) {
  const Vec3 lo = a.cwiseMin(b), hi = a.cwiseMax(b);
  return (box.min - hi).cwiseMax(lo - box.max).cwiseMax(0.0).norm();
}

}  // namespace

std::string object_name(const Chain& chain, int id) {
  if (id == kFloor) return "floor";
  if (id == kTable) return "table";
  if (id >= 0 && id < static_cast<int>(chain.bodies().size()))
    return "link '" + chain.bodies()[id].links[0] + "'";
  return "object " + std::to_string(id);
}

// ---------------------------------------------------------------------------------------------
// CollisionChecker

struct CollisionChecker::Impl {
  const Chain& chain;
  WorldOptions opt;
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &config};
  Shapes shapes;
  btCollisionObject floor, table;
  std::vector<std::unique_ptr<btCollisionObject>> bodies;  // index = body; null: no geometry
  std::vector<Pose> poses;
  std::vector<ContactPair> pairs;

  // The bound that answers most queries without Bullet: every watched pair (the ones Bullet's
  // groups, masks and ignore lists let through), with a bounding capsule and a bounding box of
  // each primitive on both sides. Shapes lie inside both, so a bound above the slack means
  // Bullet would report no contact for the pair.
  struct Watched {
    int a, b;   // body indices, a > b; b may be kFloor or kTable
    int first;  // joints first .. a-1 move body a relative to b
  };
  std::vector<std::vector<Capsule>> capsules;  // per body, body frame
  std::vector<std::vector<Capsule>> placed;    // per body, base frame (scratch)
  std::vector<std::vector<Obb>> boxes;         // per body, body frame
  std::vector<std::vector<Obb>> placed_boxes;  // per body, base frame (scratch)
  Obb floor_obb, table_obb;
  std::vector<Watched> watched;
  Eigen::VectorXd last_q;               // pose of the last query
  std::vector<double> margin;           // per watched pair: gap at last_q less the slack, m
  bool all_apart = false;               // every margin > 0 at last_q
  mutable std::vector<double> closing;  // scratch: closing[k] = sum_{j<k} |dq_j| reach_j
  long bullet_queries = 0;

  // Lower bound of the distance between the shapes of a watched pair, from `placed` and
  // `placed_boxes`: per pair of primitives, the better of the capsule and the box bound.
  double gap(const Watched& w) const {
    double d = std::numeric_limits<double>::infinity();
    const bool world = w.b == kFloor || w.b == kTable;
    for (std::size_t i = 0; i < placed[w.a].size(); ++i) {
      const Capsule& x = placed[w.a][i];
      const Obb& xb = placed_boxes[w.a][i];
      if (world) {
        const Box3& box = w.b == kFloor ? floor_ : opt.table_box;
        double g = box_distance(x.a, x.b, box) - x.r;
        if (g <= kClearSlack) g = std::max(g, box_gap(xb, w.b == kFloor ? floor_obb : table_obb));
        d = std::min(d, g);
        continue;
      }
      for (std::size_t k = 0; k < placed[w.b].size(); ++k) {
        const Capsule& y = placed[w.b][k];
        double g = segment_distance(x.a, x.b, y.a, y.b) - x.r - y.r;
        if (g <= kClearSlack) g = std::max(g, box_gap(xb, placed_boxes[w.b][k]));
        d = std::min(d, g);
      }
    }
    return d;
  }
  Box3 floor_ = floor_box();

  Impl(const Chain& c, const WorldOptions& o) : chain(c), opt(o) {
    world.getDispatchInfo().m_deterministicOverlappingPairs = true;
    add_environment(world, shapes, o, floor, table);
    const int n = static_cast<int>(c.bodies().size());
    bodies.resize(n);
    for (int b = 0; b < n; ++b) {
      btCollisionShape* s = shapes.compound(c.bodies()[b], Pose::Identity(), o.margin_m);
      if (!s) continue;
      bodies[b] = std::make_unique<btCollisionObject>();
      bodies[b]->setCollisionShape(s);
      bodies[b]->setUserIndex(b);
    }
    for (int a = 0; a < n; ++a)
      for (int b = a + 1; b < n; ++b)
        if (bodies[a] && bodies[b] && (c.collision_exempt(a, b) || !o.self_collision)) {
          bodies[a]->setIgnoreCollisionCheck(bodies[b].get(), true);
          bodies[b]->setIgnoreCollisionCheck(bodies[a].get(), true);
        }
    Eigen::VectorXd zero = Eigen::VectorXd::Zero(c.dof());
    c.body_poses(zero, poses);
    for (int b = 0; b < n; ++b) {
      if (!bodies[b]) continue;
      bodies[b]->setWorldTransform(to_bt(poses[b]));
      if (b == 0)
        world.addCollisionObject(bodies[b].get(), kGroupBase, kGroupArm);
      else
        world.addCollisionObject(bodies[b].get(), kGroupArm, kGroupEnv | kGroupBase | kGroupArm);
    }
    capsules.resize(n);
    placed.resize(n);
    boxes.resize(n);
    placed_boxes.resize(n);
    for (int b = 0; b < n; ++b)
      for (const auto& p : c.bodies()[b].collisions) {
        capsules[b].push_back(bounding_capsule(p));
        boxes[b].push_back(bounding_box(p));
      }
    for (auto [obb, box] :
         {std::pair{&floor_obb, floor_box()}, std::pair{&table_obb, o.table_box}}) {
      obb->c = 0.5 * (box.min + box.max);
      obb->half = 0.5 * (box.max - box.min);
    }
    for (int b = 1; b < n; ++b) {
      if (!bodies[b]) continue;
      // joints before the pair's lower body carry both sides along: they cannot close the gap
      if (o.world_collision) {
        watched.push_back({b, kFloor, 0});
        if (o.table) watched.push_back({b, kTable, 0});
      }
      for (int a = 0; a < b; ++a)
        if (bodies[a] && o.self_collision && !c.collision_exempt(a, b))
          watched.push_back({b, a, a});
    }
    margin.assign(watched.size(), 0.0);
    closing.assign(c.dof() + 1, 0.0);
  }

  ~Impl() {
    for (int i = world.getNumCollisionObjects() - 1; i >= 0; --i)
      world.removeCollisionObject(world.getCollisionObjectArray()[i]);
  }
};

CollisionChecker::CollisionChecker(const Chain& chain, const WorldOptions& options)
    : impl_(std::make_unique<Impl>(chain, options)) {}
CollisionChecker::~CollisionChecker() = default;

const std::vector<ContactPair>& CollisionChecker::contacts(const Eigen::VectorXd& q) {
  Impl& s = *impl_;
  s.chain.body_poses(q, s.poses);
  // Shapes lie inside their capsules, so capsules apart by more than the slack mean shapes
  // apart, which Bullet reports as no contact: skip it.
  for (std::size_t b = 0; b < s.capsules.size(); ++b) {
    s.placed[b].resize(s.capsules[b].size());
    s.placed_boxes[b].resize(s.boxes[b].size());
    const Pose& pose = s.poses[b];
    for (std::size_t i = 0; i < s.capsules[b].size(); ++i) {
      const Capsule& c = s.capsules[b][i];
      s.placed[b][i] = {pose * c.a, pose * c.b, c.r};
      const Obb& o = s.boxes[b][i];
      s.placed_boxes[b][i] = {pose * o.c, pose.linear() * o.axes, o.half};
    }
  }
  s.last_q = q;
  s.all_apart = true;
  for (std::size_t i = 0; i < s.watched.size(); ++i) {
    s.margin[i] = s.gap(s.watched[i]) - kClearSlack;
    s.all_apart = s.all_apart && s.margin[i] > 0;
  }
  if (s.all_apart) {
    s.pairs.clear();
    return s.pairs;
  }
  ++s.bullet_queries;
  for (std::size_t b = 1; b < s.bodies.size(); ++b)
    if (s.bodies[b]) s.bodies[b]->setWorldTransform(to_bt(s.poses[b]));
  // the arm jumps between poses: start every query from empty contact caches
  for (int i = 0; i < s.dispatcher.getNumManifolds(); ++i)
    s.dispatcher.getManifoldByIndexInternal(i)->clearManifold();
  s.world.performDiscreteCollisionDetection();
  collect(s.dispatcher, s.opt.tolerance_m, s.pairs);
  return s.pairs;
}

bool CollisionChecker::proven_free(const Eigen::VectorXd& q) const {
  const Impl& s = *impl_;
  if (!s.all_apart || q.size() != s.last_q.size()) return false;
  // a point of body a moves relative to body b by at most sum_{b<=j<a} |dq_j| reach(j)
  for (int j = 0; j < q.size(); ++j)
    s.closing[j + 1] = s.closing[j] + std::abs(q[j] - s.last_q[j]) * s.chain.reach(j);
  for (std::size_t i = 0; i < s.watched.size(); ++i) {
    const auto& w = s.watched[i];
    if (!(s.closing[w.a] - s.closing[w.first] < s.margin[i])) return false;
  }
  return true;
}
long CollisionChecker::bullet_queries() const { return impl_->bullet_queries; }

// ---------------------------------------------------------------------------------------------
// PhysicsWorld

namespace {
// A link collider that also skips the chain's exempt pairs (joints meeting at one point), which
// btMultiBodyLinkCollider's parent-only rule does not cover.
class LinkCollider final : public btMultiBodyLinkCollider {
 public:
  LinkCollider(btMultiBody* mb, int link, const Chain& chain, bool self)
      : btMultiBodyLinkCollider(mb, link), chain_(chain), self_(self) {}
  bool checkCollideWithOverride(const btCollisionObject* co) const override {
    const btMultiBodyLinkCollider* other = btMultiBodyLinkCollider::upcast(co);
    if (!other || other->m_multiBody != m_multiBody) return true;
    return self_ && !chain_.collision_exempt(m_link + 1, other->m_link + 1);
  }

 private:
  const Chain& chain_;
  bool self_;
};
}  // namespace

struct PhysicsWorld::Impl {
  const Chain& chain;
  WorldOptions opt;
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  btMultiBodyDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
  Shapes shapes;
  btCollisionObject floor, table;
  std::unique_ptr<btRigidBody> target;
  std::unique_ptr<btMultiBody> mb;
  std::vector<std::unique_ptr<LinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyJointMotor>> motors;
  std::vector<std::unique_ptr<btMultiBodyJointLimitConstraint>> limits;
  std::vector<Pose> link_frames;  // Bullet link frame (COM, principal axes) in the body frame
  btAlignedObjectArray<btQuaternion> scratch_q;
  btAlignedObjectArray<btVector3> scratch_v;
  std::vector<ContactPair> pairs;

  Impl(const Chain& c, const WorldOptions& o, const Vec3& target_m) : chain(c), opt(o) {
    world.setGravity(btVector3(0, 0, static_cast<btScalar>(-o.gravity_m_s2)));
    world.getSolverInfo().m_numIterations = o.solver_iterations;
    world.getDispatchInfo().m_deterministicOverlappingPairs = true;

    add_environment(world, shapes, o, floor, table);
    // the target ball: kinematic, seen but never touched
    {
      btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, nullptr);
      owned_sphere = std::make_unique<btSphereShape>(static_cast<btScalar>(o.target_radius_m));
      info.m_collisionShape = owned_sphere.get();
      target = std::make_unique<btRigidBody>(info);
      target->setCollisionFlags(target->getCollisionFlags() |
                                btCollisionObject::CF_KINEMATIC_OBJECT |
                                btCollisionObject::CF_NO_CONTACT_RESPONSE);
      target->setActivationState(DISABLE_DEACTIVATION);
      target->setWorldTransform(to_bt(Pose(Eigen::Translation3d(target_m))));
      target->setUserIndex(-1);
      world.addRigidBody(target.get(), kGroupTarget, 0);
    }
    build_multibody();
  }

  std::unique_ptr<btSphereShape> owned_sphere;

  void build_multibody() {
    const int n = chain.dof();
    const auto& bodies = chain.bodies();
    link_frames.assign(n + 1, Pose::Identity());
    std::vector<Vec3> principal(n + 1, Vec3::Ones());
    for (int b = 1; b <= n; ++b) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(bodies[b].inertia);
      Eigen::Matrix3d r = es.eigenvectors();
      if (r.determinant() < 0) r.col(2) = -r.col(2);
      link_frames[b].linear() = r;
      link_frames[b].translation() = bodies[b].com;
      principal[b] = es.eigenvalues();
    }
    const double base_mass = bodies[0].mass > 0 ? bodies[0].mass : 1.0;
    mb = std::make_unique<btMultiBody>(n, static_cast<btScalar>(base_mass), btVector3(1, 1, 1),
                                       true, false);
    mb->setBaseWorldTransform(btTransform::getIdentity());
    for (int j = 0; j < n; ++j) {
      const Joint& jt = chain.joints()[j];
      const Pose& lp = link_frames[j];
      const Pose& lc = link_frames[j + 1];
      const Eigen::Matrix3d r_pc = lp.linear().transpose() * jt.origin.linear() * lc.linear();
      const Vec3 axis = lc.linear().transpose() * jt.axis;
      const Vec3 parent_com_to_pivot =
          lp.linear().transpose() * (jt.origin.translation() - lp.translation());
      const Vec3 pivot_to_com = lc.linear().transpose() * lc.translation();
      mb->setupRevolute(j, static_cast<btScalar>(bodies[j + 1].mass), to_bt(principal[j + 1]),
                        j - 1, to_bt_quat(r_pc.transpose()), to_bt(axis),
                        to_bt(parent_com_to_pivot), to_bt(pivot_to_com), true);
    }
    mb->finalizeMultiDof();
    mb->setLinearDamping(0);
    mb->setAngularDamping(0);
    mb->setHasSelfCollision(opt.self_collision);
    mb->setCanSleep(false);
    world.addMultiBody(mb.get());

    colliders.resize(n + 1);
    for (int b = 0; b <= n; ++b) {
      btCollisionShape* s = shapes.compound(bodies[b], link_frames[b], opt.margin_m);
      if (!s) continue;
      colliders[b] = std::make_unique<LinkCollider>(mb.get(), b - 1, chain, opt.self_collision);
      colliders[b]->setCollisionShape(s);
      colliders[b]->setUserIndex(b);
      if (b == 0) {
        colliders[b]->setCollisionFlags(btCollisionObject::CF_STATIC_OBJECT);
        mb->setBaseCollider(colliders[b].get());
        world.addCollisionObject(colliders[b].get(), kGroupBase, kGroupArm);
      } else {
        mb->getLink(b - 1).m_collider = colliders[b].get();
        world.addCollisionObject(colliders[b].get(), kGroupArm, kGroupEnv | kGroupBase | kGroupArm);
      }
    }
    for (int j = 0; j < n; ++j) {
      const Joint& jt = chain.joints()[j];
      auto m = std::make_unique<btMultiBodyJointMotor>(
          mb.get(), j, 0, static_cast<btScalar>(jt.effort * opt.time_step_s));
      world.addMultiBodyConstraint(m.get());
      motors.push_back(std::move(m));
      if (std::isfinite(jt.lower) && std::isfinite(jt.upper)) {
        auto l = std::make_unique<btMultiBodyJointLimitConstraint>(
            mb.get(), j, static_cast<btScalar>(jt.lower), static_cast<btScalar>(jt.upper));
        world.addMultiBodyConstraint(l.get());
        limits.push_back(std::move(l));
      }
    }
  }

  void update_transforms() {
    mb->forwardKinematics(scratch_q, scratch_v);
    mb->updateCollisionObjectWorldTransforms(scratch_q, scratch_v);
  }

  ~Impl() {
    for (auto& m : motors) world.removeMultiBodyConstraint(m.get());
    for (auto& l : limits) world.removeMultiBodyConstraint(l.get());
    for (auto& c : colliders)
      if (c) world.removeCollisionObject(c.get());
    world.removeMultiBody(mb.get());
    world.removeRigidBody(target.get());
    if (opt.table) world.removeCollisionObject(&table);
    world.removeCollisionObject(&floor);
  }
};

PhysicsWorld::PhysicsWorld(const Chain& chain, const WorldOptions& options,
                           const Eigen::VectorXd& q0, const Vec3& target_m)
    : impl_(std::make_unique<Impl>(chain, options, target_m)) {
  reset(q0);
}
PhysicsWorld::~PhysicsWorld() = default;

void PhysicsWorld::reset(const Eigen::VectorXd& q) {
  Impl& s = *impl_;
  for (int j = 0; j < q.size(); ++j) {
    s.mb->setJointPos(j, static_cast<btScalar>(q[j]));
    s.mb->setJointVel(j, 0);
  }
  s.update_transforms();
  command(q, Eigen::VectorXd::Zero(q.size()));
}

void PhysicsWorld::command(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  Impl& s = *impl_;
  for (int j = 0; j < q.size(); ++j) {
    s.motors[j]->setPositionTarget(static_cast<btScalar>(q[j]),
                                   static_cast<btScalar>(s.opt.position_gain));
    s.motors[j]->setVelocityTarget(static_cast<btScalar>(qd[j]),
                                   static_cast<btScalar>(s.opt.velocity_gain));
  }
}

void PhysicsWorld::step() {
  Impl& s = *impl_;
  s.world.stepSimulation(static_cast<btScalar>(s.opt.time_step_s), 0);
}

void PhysicsWorld::read(Eigen::VectorXd& q, Eigen::VectorXd& qd) const {
  const Impl& s = *impl_;
  const int n = s.mb->getNumLinks();
  q.resize(n);
  qd.resize(n);
  for (int j = 0; j < n; ++j) {
    q[j] = s.mb->getJointPos(j);
    qd[j] = s.mb->getJointVel(j);
  }
}

const std::vector<ContactPair>& PhysicsWorld::contacts() {
  Impl& s = *impl_;
  collect(s.dispatcher, s.opt.tolerance_m, s.pairs);
  return s.pairs;
}

std::vector<Pose> PhysicsWorld::body_poses() const {
  const Impl& s = *impl_;
  std::vector<Pose> out(s.link_frames.size(), Pose::Identity());
  for (int j = 0; j < s.mb->getNumLinks(); ++j) {
    const btTransform& t = s.mb->getLink(j).m_cachedWorldTransform;
    Pose p = Pose::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) p.linear()(r, c) = t.getBasis()[r][c];
      p.translation()[r] = t.getOrigin()[r];
    }
    out[j + 1] = p * s.link_frames[j + 1].inverse();
  }
  return out;
}

void PhysicsWorld::set_target(const Vec3& position_m) {
  impl_->target->setWorldTransform(to_bt(Pose(Eigen::Translation3d(position_m))));
}

}  // namespace calfree::bullet_pa10
