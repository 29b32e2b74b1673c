//! Dense Q-tables for a team: one f64 per (robot, field, state, action).

/// Sizes of a team's Q-tables.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shape {
    /// Robots N.
    pub robots: usize,
    /// Fields L.
    pub fields: usize,
    /// States per table.
    pub states: usize,
    /// Actions per state.
    pub actions: usize,
}

impl Shape {
    /// Entries of one (robot, field) table: states × actions.
    pub const fn block_len(&self) -> usize {
        self.states * self.actions
    }
    /// Entries in all tables.
    pub const fn len(&self) -> usize {
        self.robots * self.fields * self.block_len()
    }
    /// True when the tables hold no entry.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// All Q-tables of a team in one dense `Vec<f64>`, laid out robot-major:
/// index `((k·L + l)·S + s)·A + a`. Each (robot, field) table is one contiguous block of
/// S·A values, in the same order for every robot, so sharing a field is an element-wise
/// combination of N equally shaped slices.
#[derive(Debug, Clone, PartialEq)]
pub struct QTable {
    shape: Shape,
    q: Vec<f64>,
}

impl QTable {
    /// Tables of the given shape, all zero (docs/PAPER.md §7).
    pub fn zeros(shape: Shape) -> Self {
        Self {
            shape,
            q: vec![0.0; shape.len()],
        }
    }

    /// Tables from a flat vector in the layout above; `None` when the length does not fit.
    pub fn from_vec(shape: Shape, q: Vec<f64>) -> Option<Self> {
        (q.len() == shape.len()).then_some(Self { shape, q })
    }

    /// The shape.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Every value, in the layout above.
    pub fn as_slice(&self) -> &[f64] {
        &self.q
    }

    fn block_start(&self, robot: usize, field: usize) -> usize {
        assert!(robot < self.shape.robots && field < self.shape.fields);
        (robot * self.shape.fields + field) * self.shape.block_len()
    }

    /// Q^{k,l}(s, a). Panics when an index is out of range.
    pub fn get(&self, robot: usize, field: usize, state: usize, action: usize) -> f64 {
        self.row(robot, field, state)[action]
    }

    /// Sets Q^{k,l}(s, a). Panics when an index is out of range.
    pub fn set(&mut self, robot: usize, field: usize, state: usize, action: usize, v: f64) {
        self.row_mut(robot, field, state)[action] = v;
    }

    /// Q^{k,l}(s, ·), one value per action.
    pub fn row(&self, robot: usize, field: usize, state: usize) -> &[f64] {
        assert!(state < self.shape.states);
        let start = self.block_start(robot, field) + state * self.shape.actions;
        &self.q[start..start + self.shape.actions]
    }

    /// Q^{k,l}(s, ·), mutable.
    pub fn row_mut(&mut self, robot: usize, field: usize, state: usize) -> &mut [f64] {
        assert!(state < self.shape.states);
        let start = self.block_start(robot, field) + state * self.shape.actions;
        &mut self.q[start..start + self.shape.actions]
    }

    /// The whole table Q^{k,l}, states × actions, row-major.
    pub fn block(&self, robot: usize, field: usize) -> &[f64] {
        let start = self.block_start(robot, field);
        &self.q[start..start + self.shape.block_len()]
    }

    /// The whole table Q^{k,l}, mutable.
    pub fn block_mut(&mut self, robot: usize, field: usize) -> &mut [f64] {
        let start = self.block_start(robot, field);
        let len = self.shape.block_len();
        &mut self.q[start..start + len]
    }

    /// One Q-learning step (eq. 1) on Q^{k,l}(s, a):
    /// Q ← (1 − α) Q + α (ρ + γ max_â Q^{k,l}(ŝ, â)), or with target ρ alone when
    /// `next_state` is `None` (the episode ended in this iteration). Returns the new value.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        robot: usize,
        field: usize,
        state: usize,
        action: usize,
        reward: f64,
        next_state: Option<usize>,
        alpha: f64,
        gamma: f64,
    ) -> f64 {
        let target = match next_state {
            Some(ns) => {
                let best = self
                    .row(robot, field, ns)
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                reward + gamma * best
            }
            None => reward,
        };
        let q = &mut self.row_mut(robot, field, state)[action];
        *q = (1.0 - alpha) * *q + alpha * target;
        *q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> Shape {
        Shape {
            robots: 2,
            fields: 3,
            states: 4,
            actions: 5,
        }
    }

    #[test]
    fn layout_is_robot_field_state_action() {
        let mut q = QTable::zeros(shape());
        q.set(1, 2, 3, 4, 7.0);
        // ((1·3 + 2)·4 + 3)·5 + 4 = 119, the last entry of 2·3·4·5 = 120.
        assert_eq!(q.as_slice()[119], 7.0);
        q.set(0, 1, 0, 2, 5.0);
        // ((0·3 + 1)·4 + 0)·5 + 2 = 22.
        assert_eq!(q.as_slice()[22], 5.0);
        assert_eq!(q.block(0, 1)[2], 5.0);
        assert_eq!(q.row(1, 2, 3), &[0.0, 0.0, 0.0, 0.0, 7.0]);
    }

    #[test]
    fn non_terminal_update_by_hand() {
        let mut q = QTable::zeros(shape());
        q.set(0, 1, 2, 3, 0.5);
        // ŝ = 1 has values 0.2, −0.4, 1.0 (max), 0, 0.
        q.set(0, 1, 1, 0, 0.2);
        q.set(0, 1, 1, 1, -0.4);
        q.set(0, 1, 1, 2, 1.0);
        // Another robot's and another field's values must not enter the max.
        q.set(1, 1, 1, 4, 9.0);
        q.set(0, 0, 1, 4, 9.0);
        // (1 − 0.85)·0.5 + 0.85·(0.6 + 0.95·1.0) = 0.075 + 0.85·1.55 = 0.075 + 1.3175 = 1.3925
        let v = q.update(0, 1, 2, 3, 0.6, Some(1), 0.85, 0.95);
        assert!((v - 1.3925).abs() < 1e-12, "{v}");
        assert_eq!(q.get(0, 1, 2, 3), v);
    }

    #[test]
    fn terminal_update_by_hand() {
        let mut q = QTable::zeros(shape());
        q.set(1, 0, 0, 0, -0.2);
        q.set(1, 0, 3, 1, 5.0); // would be the max of ŝ = 3, must be ignored
        // (1 − 0.6)·(−0.2) + 0.6·0.8 = −0.08 + 0.48 = 0.4
        let v = q.update(1, 0, 0, 0, 0.8, None, 0.6, 0.95);
        assert!((v - 0.4).abs() < 1e-12, "{v}");
    }

    #[test]
    fn update_with_all_negative_next_row_uses_the_negative_max() {
        let mut q = QTable::zeros(shape());
        for a in 0..5 {
            q.set(0, 0, 1, a, -1.0 - a as f64);
        }
        // max = −1: 0.15·0 + 0.85·(0 + 0.95·(−1)) = −0.8075
        let v = q.update(0, 0, 0, 0, 0.0, Some(1), 0.85, 0.95);
        assert!((v + 0.8075).abs() < 1e-12, "{v}");
    }
}
