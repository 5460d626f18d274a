//! The static environment the agents move in (paper Sec. 3): the workspace
//! box `W`, obstacles and targets as vertical prisms, and the regions that
//! repel a sensor (obstacles and, optionally, the workspace's walls).

use crate::agent::typed_id;
use crate::geometry::{Shape, Wall, farthest_vertex_pair};
use glam::{DVec2, DVec3};

typed_id!(
    /// Index of a target in visiting order (0-based; 1-based in files).
    TargetId
);
typed_id!(
    /// Index of an obstacle in file order (0-based; 1-based in files).
    ObstacleId
);

/// The workspace box `W` (docs/model.md §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    /// Lower corner (m); paper: `(-2, -2, 0)`.
    pub min: DVec3,
    /// Upper corner (m); paper: `(2, 2, 1.5)`.
    pub max: DVec3,
    /// Whether the four vertical faces repel sensors like obstacles (default
    /// true; docs/model.md §1).
    pub walls: bool,
}

impl Workspace {
    /// Whether the xy point lies in the closed footprint of `W`.
    pub fn contains_xy(&self, p: DVec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Whether the point lies in the closed box `W`.
    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The four walls as half-planes, in the order `x_min, x_max, y_min,
    /// y_max` (docs/model.md §9), whether or not `walls` is on.
    pub fn wall_shapes(&self) -> [(Wall, Shape); 4] {
        let wall = |wall, bound| (wall, Shape::HalfPlane { wall, bound });
        [
            wall(Wall::XMin, self.min.x),
            wall(Wall::XMax, self.max.x),
            wall(Wall::YMin, self.min.y),
            wall(Wall::YMax, self.max.y),
        ]
    }
}

/// A vertical prism: a convex footprint and a height (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Prism {
    /// The footprint in the xy plane.
    pub footprint: Shape,
    /// Height above the ground (m): drawn, and blocking links under line of
    /// sight (docs/network.md); the sensors' field sees only the footprint.
    pub height: f64,
}

/// A target `T_j` (docs/model.md §1).
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its footprint and height.
    pub prism: Prism,
    /// The reference points `o1`, `o2` of `rho_t` (eq. 8), inside the target.
    pub points: [DVec2; 2],
    /// The sensor group that pursues it (`None`: the sensors without a
    /// group, or the whole team when there are no groups).
    pub group: Option<String>,
}

impl Target {
    /// A target over `prism` with its default reference points (see
    /// [`Target::default_points`]).
    pub fn new(prism: Prism) -> Target {
        let points = Target::default_points(&prism.footprint);
        Target { prism, points, group: None }
    }

    /// The default reference points `o1, o2` of a footprint (docs/model.md
    /// §1 and §9): a box's local corners `(-hx, -hy)` and `(+hx, +hy)`, a
    /// circle's `centre -/+ (r, 0)`, a polygon's two farthest vertices
    /// (first pair in file order on ties).
    pub fn default_points(footprint: &Shape) -> [DVec2; 2] {
        match footprint {
            Shape::Box(b) => {
                let c = b.corners();
                [c[0], c[2]]
            }
            Shape::Circle { center, radius } => {
                [*center - DVec2::new(*radius, 0.0), *center + DVec2::new(*radius, 0.0)]
            }
            Shape::Polygon(p) => {
                let (a, b) = farthest_vertex_pair(p.vertices());
                [a, b]
            }
            Shape::HalfPlane { .. } => unreachable!("targets are never half-planes"),
        }
    }
}

/// What repels a sensor: an obstacle or a wall.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RepellerId {
    /// An obstacle of the file.
    Obstacle(ObstacleId),
    /// A face of the workspace (when `walls = true`).
    Wall(Wall),
}

/// One repelling region with its identity.
#[derive(Debug, Clone, PartialEq)]
pub struct Repeller {
    /// Which obstacle or wall.
    pub id: RepellerId,
    /// Its footprint.
    pub shape: Shape,
}

/// The regions that repel a sensor: the obstacles in file order, then, when
/// `workspace.walls` is on, the walls in the order `x_min, x_max, y_min,
/// y_max` (docs/model.md, "The world").
pub fn repellers(obstacles: &[Prism], workspace: &Workspace) -> Vec<Repeller> {
    let mut out: Vec<Repeller> = obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| Repeller { id: RepellerId::Obstacle(ObstacleId(k)), shape: o.footprint.clone() })
        .collect();
    if workspace.walls {
        let walls = workspace.wall_shapes();
        out.extend(walls.into_iter().map(|(wall, shape)| Repeller { id: RepellerId::Wall(wall), shape }));
    }
    out
}
