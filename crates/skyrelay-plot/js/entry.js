// The parts of three.js that replay.html uses, bundled into one classic
// script (global SKY3) so the page works from file:// with no module loader.
export {
  AmbientLight, BoxGeometry, BufferAttribute, BufferGeometry, CircleGeometry, Color, ConeGeometry,
  CylinderGeometry, DirectionalLight, DoubleSide, ExtrudeGeometry, GridHelper, Group, Line, LineBasicMaterial,
  LineDashedMaterial, LineLoop, LineSegments, Mesh, MeshBasicMaterial, MeshLambertMaterial, PerspectiveCamera,
  Scene, Shape, SphereGeometry, Vector2, Vector3, WebGLRenderer, EdgesGeometry, RingGeometry,
} from "three";
export { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
