//! A large team stepped on a thread of rayon's global pool
//! (`swarm::join_thread_pool`, as `skyrelay run` steps one) gives the bits
//! it gives on one thread. A test binary of its own: the global pool is
//! built once per process.

#[path = "../benches/scale_scenario.rs"]
mod scale_scenario;

#[test]
fn a_team_stepped_on_a_thread_of_the_pool_gives_the_same_bits() {
    // Past the parallel integration and searches, with walls and obstacles.
    let s = scale_scenario::scale_scenario(skyrelay::integrate::PARALLEL_FROM + 76, 120, 0.3);
    let alone = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let one = alone.install(|| skyrelay::Simulation::run_to_memory(&s).unwrap());

    assert_eq!(rayon::current_thread_index(), None, "not yet in a pool");
    assert!(skyrelay::swarm::join_thread_pool(), "the process's first global pool");
    assert_eq!(rayon::current_thread_index(), Some(0), "this thread is the pool's first");
    assert!(!skyrelay::swarm::join_thread_pool(), "built once");
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    assert!(rayon::current_num_threads() >= 2 || cores == 1 || std::env::var_os("RAYON_NUM_THREADS").is_some());

    let joined = skyrelay::Simulation::run_to_memory(&s).unwrap();
    assert_eq!(one.sensors, joined.sensors);
    assert_eq!(one.rows, joined.rows);
}
