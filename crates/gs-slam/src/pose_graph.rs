//! SE(3) pose-graph optimisation: Levenberg-Marquardt with Huber-weighted edges.
//!
//! Error of edge (i, j) with measurement `Z = T_i^-1 T_j`: `e = log(T_i^-1 T_j Z^-1)`, the
//! left-perturbation convention GICP's information matrices are expressed in. Node updates are
//! left perturbations in the world frame; node 0 is held fixed (gauge). Jacobians are numerical
//! (central differences); the block-sparse normal equations are solved by faer's sparse
//! Cholesky (crate::block_sparse). No pose-graph crate fitted: factrs and tiny-solver pull
//! nalgebra 0.34 next to our 0.35.

use crate::block_sparse::BlockSystem;
use crate::config::PoseGraphConfig;
use crate::icp::{exp_left, log_pose, renormalise};
use crate::{Result, SlamError};
use gs_core::Pose;
use nalgebra::{Matrix6, Vector6};
use serde::{Deserialize, Serialize};

/// Central-difference step for the numerical Jacobians.
const JACOBIAN_STEP: f64 = 1e-6;
/// Damping grows/shrinks by this factor on rejected/accepted steps.
const LAMBDA_FACTOR: f64 = 10.0;

/// What produced an edge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EdgeKind {
    /// Between keyframes close in time.
    Odometry,
    /// A verified loop closure.
    Loop,
}

/// A relative-pose constraint between nodes `from` and `to`.
#[derive(Debug, Clone)]
pub struct Edge {
    /// Index of node i.
    pub from: usize,
    /// Index of node j.
    pub to: usize,
    /// Measured `T_i^-1 T_j`.
    pub measurement: Pose,
    /// Information (left perturbation, [translation, rotation]).
    pub information: Matrix6<f64>,
    /// Odometry or loop.
    pub kind: EdgeKind,
}

/// What an optimisation did.
#[derive(Debug, Clone)]
pub struct OptimiseReport {
    /// Robust cost before.
    pub initial_cost: f64,
    /// Robust cost after.
    pub final_cost: f64,
    /// LM iterations run.
    pub iterations: usize,
}

fn edge_error(nodes: &[Pose], e: &Edge) -> Vector6<f64> {
    log_pose(&(nodes[e.from].inverse() * nodes[e.to] * e.measurement.inverse()))
}

/// The error of `e` with its `slot` node (0: from, 1: to) moved by the left perturbation `d`.
fn perturbed_error(nodes: &[Pose], e: &Edge, slot: usize, d: &Vector6<f64>) -> Vector6<f64> {
    let (mut from, mut to) = (nodes[e.from], nodes[e.to]);
    let moved = if slot == 0 { &mut from } else { &mut to };
    *moved = exp_left(d) * *moved;
    log_pose(&(from.inverse() * to * e.measurement.inverse()))
}

fn huber_weight(chi2: f64, delta: f64) -> f64 {
    let r = chi2.sqrt();
    if r <= delta {
        1.0
    } else {
        delta / r
    }
}

fn robust_cost(nodes: &[Pose], edges: &[Edge], delta: f64) -> f64 {
    edges
        .iter()
        .map(|e| {
            let r = edge_error(nodes, e);
            let chi2 = (r.transpose() * e.information * r)[0].max(0.0);
            let s = chi2.sqrt();
            if s <= delta {
                chi2
            } else {
                2.0 * delta * s - delta * delta
            }
        })
        .sum()
}

/// Optimises `nodes` (T_world_cam) in place under `edges`; node 0 stays fixed.
pub fn optimise(
    nodes: &mut [Pose],
    edges: &[Edge],
    cfg: &PoseGraphConfig,
) -> Result<OptimiseReport> {
    optimise_from(nodes, edges, cfg, 1)
}

/// Like [`optimise`] with nodes `0..fixed` held fixed (at least node 0): a local window over
/// the newest nodes costs what the window costs, not what the whole graph does. Edges between
/// fixed nodes are left out (their cost cannot change).
pub fn optimise_from(
    nodes: &mut [Pose],
    edges: &[Edge],
    cfg: &PoseGraphConfig,
    fixed: usize,
) -> Result<OptimiseReport> {
    let n = nodes.len();
    let fixed = fixed.max(1);
    if let Some(bad) = edges
        .iter()
        .find(|e| e.from >= n || e.to >= n || e.from == e.to)
    {
        return Err(SlamError::InvalidInput(format!(
            "edge {} -> {} outside the graph",
            bad.from, bad.to
        )));
    }
    if n <= fixed || edges.is_empty() {
        let c = robust_cost(nodes, edges, cfg.huber_delta);
        return Ok(OptimiseReport {
            initial_cost: c,
            final_cost: c,
            iterations: 0,
        });
    }
    let mut floor = Matrix6::zeros();
    for k in 0..3 {
        floor[(k, k)] = cfg.information_floor[0];
        floor[(k + 3, k + 3)] = cfg.information_floor[1];
    }
    let edges: Vec<Edge> = edges
        .iter()
        .filter(|e| e.from.max(e.to) >= fixed)
        .map(|e| Edge {
            information: e.information + floor,
            ..e.clone()
        })
        .collect();
    let edges = edges.as_slice();
    let initial_cost = robust_cost(nodes, edges, cfg.huber_delta);
    let mut lambda = cfg.initial_lambda;
    let mut cost = initial_cost;
    let mut iterations = 0;
    for _ in 0..cfg.iterations {
        iterations += 1;
        let mut sys = BlockSystem::new(n - fixed);
        for e in edges {
            let r = edge_error(nodes, e);
            let chi2 = (r.transpose() * e.information * r)[0].max(0.0);
            let w = huber_weight(chi2, cfg.huber_delta);
            let omega = e.information * w;
            let mut jac = [Matrix6::<f64>::zeros(), Matrix6::<f64>::zeros()];
            for (slot, j) in jac.iter_mut().enumerate() {
                for k in 0..6 {
                    let mut d = Vector6::zeros();
                    d[k] = JACOBIAN_STEP;
                    let plus = perturbed_error(nodes, e, slot, &d);
                    let minus = perturbed_error(nodes, e, slot, &(-d));
                    j.set_column(k, &((plus - minus) / (2.0 * JACOBIAN_STEP)));
                }
            }
            let ids = [e.from, e.to];
            for a in 0..2 {
                if ids[a] < fixed {
                    continue;
                }
                let ja_t_o = jac[a].transpose() * omega;
                sys.add_gradient(ids[a] - fixed, &(ja_t_o * r));
                for b in 0..2 {
                    if ids[b] < fixed {
                        continue;
                    }
                    sys.add_block(ids[a] - fixed, ids[b] - fixed, &(ja_t_o * jac[b]));
                }
            }
        }
        let mut accepted = false;
        while !accepted && lambda < 1e12 {
            let Some(delta) = sys.solve_damped(lambda) else {
                lambda *= LAMBDA_FACTOR;
                continue;
            };
            if delta.amax() > cfg.max_step {
                lambda *= LAMBDA_FACTOR;
                continue;
            }
            let mut trial = nodes.to_vec();
            for i in fixed..n {
                let d = Vector6::from_iterator(delta.rows(6 * (i - fixed), 6).iter().copied());
                trial[i] = renormalise(&(exp_left(&d) * nodes[i]));
            }
            let c = robust_cost(&trial, edges, cfg.huber_delta);
            if c < cost {
                nodes.copy_from_slice(&trial);
                let rel = (cost - c) / cost.max(f64::MIN_POSITIVE);
                cost = c;
                lambda = (lambda / LAMBDA_FACTOR).max(1e-12);
                accepted = true;
                if rel < cfg.tolerance {
                    return Ok(OptimiseReport {
                        initial_cost,
                        final_cost: cost,
                        iterations,
                    });
                }
            } else {
                lambda *= LAMBDA_FACTOR;
            }
        }
        if !accepted {
            break;
        }
    }
    Ok(OptimiseReport {
        initial_cost,
        final_cost: cost,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A square loop of 8 poses, odometry with a known bias plus one exact loop edge.
    #[test]
    fn loop_closure_pulls_drifted_square_back() {
        let truth: Vec<Pose> = (0..8)
            .map(|i| {
                let a = i as f64 * std::f64::consts::FRAC_PI_4;
                Pose::new(
                    Vector3::new(a.cos(), a.sin(), 0.0),
                    Vector3::new(0.0, 0.0, a + 1.5),
                )
            })
            .collect();
        let info = Matrix6::identity() * 100.0;
        let bias = Pose::new(Vector3::new(0.02, 0.01, 0.0), Vector3::new(0.0, 0.0, 0.02));
        let mut edges = Vec::new();
        let mut nodes = vec![truth[0]];
        for i in 0..7 {
            let z = truth[i].inverse() * truth[i + 1] * bias;
            nodes.push(nodes[i] * z);
            edges.push(Edge {
                from: i,
                to: i + 1,
                measurement: z,
                information: info,
                kind: EdgeKind::Odometry,
            });
        }
        let z = truth[7].inverse() * truth[0];
        edges.push(Edge {
            from: 7,
            to: 0,
            measurement: z,
            information: info,
            kind: EdgeKind::Loop,
        });
        let err = |ns: &[Pose]| -> f64 {
            ns.iter()
                .zip(&truth)
                .map(|(a, b)| (a.translation.vector - b.translation.vector).norm())
                .fold(0.0, f64::max)
        };
        let before = err(&nodes);
        let rep = optimise(&mut nodes, &edges, &PoseGraphConfig::default()).expect("optimise");
        let after = err(&nodes);
        assert!(rep.final_cost < rep.initial_cost);
        // The bias is spread around the loop: the worst error shrinks a lot, node 0 stays.
        assert!(after < before * 0.35, "before {before} after {after}");
        assert!((nodes[0].to_matrix() - truth[0].to_matrix()).norm() < 1e-12);
    }

    /// A window over the newest nodes moves only them, onto their exact odometry.
    #[test]
    fn a_local_window_holds_the_older_nodes() {
        let truth: Vec<Pose> = (0..10)
            .map(|i| Pose::new(Vector3::new(i as f64 * 0.2, 0.0, 0.0), Vector3::zeros()))
            .collect();
        let edges: Vec<Edge> = (0..9)
            .map(|i| Edge {
                from: i,
                to: i + 1,
                measurement: truth[i].inverse() * truth[i + 1],
                information: Matrix6::identity() * 1e4,
                kind: EdgeKind::Odometry,
            })
            .collect();
        let shift = Pose::new(Vector3::new(0.0, 0.05, 0.0), Vector3::zeros());
        let mut nodes: Vec<Pose> = truth.iter().map(|p| shift * p).collect();
        nodes[0] = truth[0];
        let before = nodes.clone();
        optimise_from(&mut nodes, &edges, &PoseGraphConfig::default(), 6).expect("optimise");
        assert_eq!(&nodes[..6], &before[..6], "held nodes moved");
        for i in 6..10 {
            // Each free node sits on node 5 plus the exact odometry.
            let want = nodes[5] * (truth[5].inverse() * truth[i]);
            let d = (nodes[i].translation.vector - want.translation.vector).norm();
            assert!(d < 1e-3, "node {i}: {d}");
        }
        let mut all = before.clone();
        optimise(&mut all, &edges, &PoseGraphConfig::default()).expect("optimise");
        assert!((all[5].translation.vector - truth[5].translation.vector).norm() < 1e-3);
    }

    #[test]
    fn a_wrong_loop_is_damped_by_the_robust_kernel() {
        let truth: Vec<Pose> = (0..6)
            .map(|i| Pose::new(Vector3::new(i as f64 * 0.2, 0.0, 0.0), Vector3::zeros()))
            .collect();
        let info = Matrix6::identity() * 1e4;
        let mut edges: Vec<Edge> = (0..5)
            .map(|i| Edge {
                from: i,
                to: i + 1,
                measurement: truth[i].inverse() * truth[i + 1],
                information: info,
                kind: EdgeKind::Odometry,
            })
            .collect();
        edges.push(Edge {
            from: 5,
            to: 0,
            measurement: Pose::identity(),
            information: info,
            kind: EdgeKind::Loop,
        });
        let mut nodes = truth.clone();
        optimise(&mut nodes, &edges, &PoseGraphConfig::default()).expect("optimise");
        let worst = nodes
            .iter()
            .zip(&truth)
            .map(|(a, b)| (a.translation.vector - b.translation.vector).norm())
            .fold(0.0, f64::max);
        // Without a robust kernel the 1 m wrong loop would drag the chain by ~0.5 m.
        assert!(worst < 0.25, "worst {worst}");
    }
}
