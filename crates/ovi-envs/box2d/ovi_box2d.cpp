// A minimal C interface to Box2D for ovi-envs' LunarLander: exactly the calls
// Gymnasium's lunar_lander.py makes through pybox2d, nothing more. Bodies are tagged
// through their user data; the contact listener mirrors Gymnasium's ContactDetector.

#include <stdint.h>

#include <Box2D/Collision/Shapes/b2EdgeShape.h>
#include <Box2D/Collision/Shapes/b2PolygonShape.h>
#include <Box2D/Dynamics/Contacts/b2Contact.h>
#include <Box2D/Dynamics/Joints/b2RevoluteJoint.h>
#include <Box2D/Dynamics/b2Body.h>
#include <Box2D/Dynamics/b2Fixture.h>
#include <Box2D/Dynamics/b2World.h>
#include <Box2D/Dynamics/b2WorldCallbacks.h>

extern "C" {

// Tags stored in body user data (0 = untagged). Kept in sync with lunar_lander.rs.
enum { OVI_TAG_NONE = 0, OVI_TAG_MOON = 1, OVI_TAG_LANDER = 2, OVI_TAG_LEG0 = 3, OVI_TAG_LEG1 = 4 };

struct OviContactFlags {
    uint8_t game_over;
    uint8_t legs[2];
};

struct OviBodyState {
    float x, y, angle, vx, vy, omega;
    uint8_t awake;
};

}  // extern "C"

namespace {

intptr_t tag_of(b2Fixture* f) { return reinterpret_cast<intptr_t>(f->GetBody()->GetUserData()); }

// Gymnasium's ContactDetector: BeginContact sets game_over when the lander is involved
// and sets a leg's ground_contact; EndContact clears it. Events arrive in Box2D's order.
class Listener : public b2ContactListener {
public:
    OviContactFlags flags = {0, {0, 0}};

    void BeginContact(b2Contact* contact) override {
        intptr_t a = tag_of(contact->GetFixtureA());
        intptr_t b = tag_of(contact->GetFixtureB());
        if (a == OVI_TAG_LANDER || b == OVI_TAG_LANDER) flags.game_over = 1;
        if (a == OVI_TAG_LEG0 || b == OVI_TAG_LEG0) flags.legs[0] = 1;
        if (a == OVI_TAG_LEG1 || b == OVI_TAG_LEG1) flags.legs[1] = 1;
    }

    void EndContact(b2Contact* contact) override {
        intptr_t a = tag_of(contact->GetFixtureA());
        intptr_t b = tag_of(contact->GetFixtureB());
        if (a == OVI_TAG_LEG0 || b == OVI_TAG_LEG0) flags.legs[0] = 0;
        if (a == OVI_TAG_LEG1 || b == OVI_TAG_LEG1) flags.legs[1] = 0;
    }
};

}  // namespace

// The listener is declared first so that it outlives the world during destruction.
struct OviWorld {
    Listener listener;
    b2World world;
    explicit OviWorld(const b2Vec2& gravity) : world(gravity) { world.SetContactListener(&listener); }
};

extern "C" {

OviWorld* ovi_world_new(float gx, float gy) { return new OviWorld(b2Vec2(gx, gy)); }

void ovi_world_free(OviWorld* w) { delete w; }

void ovi_world_step(OviWorld* w, float dt, int32_t velocity_iterations, int32_t position_iterations) {
    w->world.Step(dt, velocity_iterations, position_iterations);
}

OviContactFlags ovi_world_contacts(const OviWorld* w) { return w->listener.flags; }

b2Body* ovi_body_new(OviWorld* w, int32_t dynamic, float x, float y, float angle, intptr_t tag) {
    b2BodyDef def;
    def.type = dynamic ? b2_dynamicBody : b2_staticBody;
    def.position.Set(x, y);
    def.angle = angle;
    def.userData = reinterpret_cast<void*>(tag);
    return w->world.CreateBody(&def);
}

static void add_fixture(b2Body* body, const b2Shape* shape, float density, float friction, float restitution,
                        uint16_t category, uint16_t mask) {
    b2FixtureDef def;
    def.shape = shape;
    def.density = density;
    def.friction = friction;
    def.restitution = restitution;
    def.filter.categoryBits = category;
    def.filter.maskBits = mask;
    body->CreateFixture(&def);
}

void ovi_body_add_edge(b2Body* body, float x1, float y1, float x2, float y2, float density, float friction) {
    b2EdgeShape shape;
    shape.Set(b2Vec2(x1, y1), b2Vec2(x2, y2));
    b2FixtureDef defaults;
    add_fixture(body, &shape, density, friction, defaults.restitution, defaults.filter.categoryBits,
                defaults.filter.maskBits);
}

// `xy` holds n (x, y) pairs; b2PolygonShape::Set computes the hull as pybox2d does.
void ovi_body_add_polygon(b2Body* body, const float* xy, int32_t n, float density, float friction,
                          float restitution, uint16_t category, uint16_t mask) {
    b2Vec2 verts[b2_maxPolygonVertices];
    if (n > b2_maxPolygonVertices) n = b2_maxPolygonVertices;
    for (int32_t i = 0; i < n; ++i) verts[i].Set(xy[2 * i], xy[2 * i + 1]);
    b2PolygonShape shape;
    shape.Set(verts, n);
    add_fixture(body, &shape, density, friction, restitution, category, mask);
}

void ovi_body_add_box(b2Body* body, float hw, float hh, float density, float friction, float restitution,
                      uint16_t category, uint16_t mask) {
    b2PolygonShape shape;
    shape.SetAsBox(hw, hh);
    add_fixture(body, &shape, density, friction, restitution, category, mask);
}

void ovi_revolute_new(OviWorld* w, b2Body* a, b2Body* b, float anchor_ax, float anchor_ay, float anchor_bx,
                      float anchor_by, float reference_angle, int32_t enable_motor, int32_t enable_limit,
                      float max_motor_torque, float motor_speed, float lower_angle, float upper_angle) {
    b2RevoluteJointDef def;
    def.bodyA = a;
    def.bodyB = b;
    def.localAnchorA.Set(anchor_ax, anchor_ay);
    def.localAnchorB.Set(anchor_bx, anchor_by);
    def.referenceAngle = reference_angle;
    def.enableMotor = enable_motor != 0;
    def.enableLimit = enable_limit != 0;
    def.maxMotorTorque = max_motor_torque;
    def.motorSpeed = motor_speed;
    def.lowerAngle = lower_angle;
    def.upperAngle = upper_angle;
    w->world.CreateJoint(&def);
}

void ovi_body_apply_force_to_center(b2Body* body, float fx, float fy, int32_t wake) {
    body->ApplyForceToCenter(b2Vec2(fx, fy), wake != 0);
}

void ovi_body_apply_linear_impulse(b2Body* body, float ix, float iy, float px, float py, int32_t wake) {
    body->ApplyLinearImpulse(b2Vec2(ix, iy), b2Vec2(px, py), wake != 0);
}

void ovi_body_state(const b2Body* body, OviBodyState* out) {
    const b2Vec2& p = body->GetPosition();
    const b2Vec2& v = body->GetLinearVelocity();
    out->x = p.x;
    out->y = p.y;
    out->angle = body->GetAngle();
    out->vx = v.x;
    out->vy = v.y;
    out->omega = body->GetAngularVelocity();
    out->awake = body->IsAwake() ? 1 : 0;
}

}  // extern "C"
