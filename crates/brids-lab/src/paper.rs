//! The paper's reported numbers (Son, Choi & Ahn 2014), for reports beside ours.

/// One row of the paper's Table 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table2Row {
    /// Experiment id as in the paper.
    pub id: &'static str,
    /// "Type of intelligence" column.
    pub intelligence: &'static str,
    /// Number of agents.
    pub agents: usize,
    /// Sharing column.
    pub sharing: &'static str,
    /// Number of episodes.
    pub episodes: usize,
    /// Number of actions ("–" for the human operator).
    pub actions: Option<usize>,
    /// Success rate, as a fraction.
    pub success_rate: f64,
}

/// Table 2 of the paper.
pub const TABLE2: [Table2Row; 6] = [
    Table2Row {
        id: "I",
        intelligence: "Human operator",
        agents: 1,
        sharing: "–",
        episodes: 10,
        actions: None,
        success_rate: 0.80,
    },
    Table2Row {
        id: "II",
        intelligence: "FL + RL",
        agents: 1,
        sharing: "–",
        episodes: 32,
        actions: Some(8),
        success_rate: 0.50,
    },
    Table2Row {
        id: "III",
        intelligence: "RL (simple reward)",
        agents: 1,
        sharing: "–",
        episodes: 32,
        actions: Some(8),
        success_rate: 0.1875,
    },
    Table2Row {
        id: "IV",
        intelligence: "FL + RL + EMS",
        agents: 2,
        sharing: "yes",
        episodes: 30,
        actions: Some(8),
        success_rate: 0.80,
    },
    Table2Row {
        id: "A",
        intelligence: "FL + RL",
        agents: 2,
        sharing: "no",
        episodes: 30,
        actions: Some(24),
        success_rate: 0.30,
    },
    Table2Row {
        id: "B",
        intelligence: "FL + RL + EMS",
        agents: 2,
        sharing: "yes",
        episodes: 30,
        actions: Some(24),
        success_rate: 16.0 / 30.0,
    },
];

/// The Table 2 row of experiment `id`, if the paper has one.
pub fn table2(id: &str) -> Option<&'static Table2Row> {
    TABLE2.iter().find(|r| r.id == id)
}

/// One experiment of the paper's Table 1 with its per-episode detail (Tables 5 and 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1Row {
    /// "A" or "B".
    pub id: &'static str,
    /// Episodes run.
    pub episodes: usize,
    /// Successful episodes.
    pub successes: usize,
    /// Iterations over all episodes.
    pub iterations: usize,
    /// Lap time over all episodes, s.
    pub lap_time_s: f64,
    /// Success rate per beetle 1..4, as fractions.
    pub per_beetle: [f64; 4],
    /// Iterations per episode (Table 5 / 6).
    pub episode_iterations: [u32; 30],
    /// Lap time per episode, s (Table 5 / 6).
    pub episode_lap_time_s: [u32; 30],
    /// Beetle per episode (Table 5 / 6).
    pub episode_beetle: [u8; 30],
    /// The paper's table with the per-episode detail ("Table 5").
    pub detail_table: &'static str,
    /// The paper's figure of iterations and lap time per episode ("11").
    pub figure: &'static str,
}

/// The experiments of the paper's Table 1.
pub const TABLE1: [Table1Row; 2] = [TABLE1_A, TABLE1_B];

/// The Table 1 row (with per-episode detail) of experiment `id`, if the paper has one.
pub fn table1(id: &str) -> Option<&'static Table1Row> {
    TABLE1.iter().find(|r| r.id == id)
}

/// The comparisons the paper draws, baseline first: B against A (does sharing help?)
/// and II against III (does the fuzzy reward help?). The default run reports these.
pub fn comparisons() -> Vec<crate::summary::CompareSpec> {
    [("A", "B"), ("III", "II")]
        .into_iter()
        .map(|(a, b)| crate::summary::CompareSpec {
            a: a.into(),
            b: b.into(),
            paired: true,
        })
        .collect()
}

/// Experiment A (Tables 1 and 5).
pub const TABLE1_A: Table1Row = Table1Row {
    id: "A",
    episodes: 30,
    successes: 9,
    iterations: 690,
    lap_time_s: 7759.0,
    per_beetle: [0.60, 2.0 / 9.0, 0.20, 0.0],
    episode_iterations: [
        66, 11, 39, 15, 44, 16, 28, 18, 40, 20, 28, 37, 26, 49, 34, 28, 6, 15, 20, 9, 13, 10, 11,
        14, 10, 16, 12, 11, 37, 7,
    ],
    episode_lap_time_s: [
        710, 132, 401, 237, 560, 190, 441, 176, 353, 205, 303, 402, 263, 609, 343, 342, 59, 134,
        215, 77, 137, 103, 101, 149, 101, 185, 160, 119, 462, 90,
    ],
    episode_beetle: [
        1, 1, 1, 2, 2, 2, 3, 4, 4, 4, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 1, 1, 1, 2, 2,
    ],
    detail_table: "Table 5",
    figure: "11",
};

/// Experiment B (Tables 1 and 6).
pub const TABLE1_B: Table1Row = Table1Row {
    id: "B",
    episodes: 30,
    successes: 16,
    iterations: 795,
    lap_time_s: 7665.0,
    per_beetle: [0.70, 1.0 / 3.0, 0.20, 5.0 / 6.0],
    episode_iterations: [
        61, 44, 27, 26, 15, 11, 20, 30, 32, 13, 31, 7, 39, 24, 35, 39, 23, 21, 13, 38, 12, 24, 19,
        15, 22, 31, 34, 36, 28, 25,
    ],
    episode_lap_time_s: [
        665, 462, 244, 250, 251, 125, 209, 249, 301, 146, 288, 89, 373, 218, 388, 401, 215, 196,
        140, 343, 111, 171, 167, 140, 160, 297, 249, 356, 257, 204,
    ],
    episode_beetle: [
        1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 1, 1, 1, 1, 2, 2, 2, 2, 3, 4, 4, 1, 1, 2,
    ],
    detail_table: "Table 6",
    figure: "12",
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_5_and_6_add_up_to_table_1() {
        for t in TABLE1 {
            let it: u32 = t.episode_iterations.iter().sum();
            assert_eq!(it as usize, t.iterations, "{}", t.id);
            let lap: u32 = t.episode_lap_time_s.iter().sum();
            assert_eq!(f64::from(lap), t.lap_time_s, "{}", t.id);
        }
    }
}
