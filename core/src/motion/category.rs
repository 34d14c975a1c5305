//! Dance categories used to organise the motion database (paper Table 2) plus user categories.

use serde::{Deserialize, Serialize};

/// The dance category of a clip.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(into = "String", from = "String")]
pub enum Category {
    Ballet,
    Modern,
    KPop,
    Latin,
    KoreanTraditional,
    #[default]
    Other,
    /// A category the user named; stored as written (trimmed).
    User(String),
}

impl Category {
    /// The built-in categories, in display order.
    pub const BUILT_IN: [Self; 6] = [
        Self::Ballet,
        Self::Modern,
        Self::KPop,
        Self::Latin,
        Self::KoreanTraditional,
        Self::Other,
    ];

    /// Stable identifier used in the database, on the command line and in files.
    pub fn as_str(&self) -> &str {
        match self {
            Self::Ballet => "ballet",
            Self::Modern => "modern",
            Self::KPop => "kpop",
            Self::Latin => "latin",
            Self::KoreanTraditional => "korean-traditional",
            Self::Other => "other",
            Self::User(name) => name,
        }
    }

    /// Human-readable label for the UI.
    pub fn label(&self) -> &str {
        match self {
            Self::Ballet => "Ballet",
            Self::Modern => "Modern",
            Self::KPop => "K-pop",
            Self::Latin => "Latin",
            Self::KoreanTraditional => "Korean traditional",
            Self::Other => "Other",
            Self::User(name) => name,
        }
    }

    /// Parses an identifier or label, case-insensitively; anything else becomes a user category.
    pub fn parse(text: &str) -> Self {
        let text = text.trim();
        let key: String = text
            .to_lowercase()
            .chars()
            .filter(char::is_ascii_alphanumeric)
            .collect();
        match key.as_str() {
            "ballet" => Self::Ballet,
            "modern" => Self::Modern,
            "kpop" => Self::KPop,
            "latin" | "salsa" => Self::Latin,
            "koreantraditional" | "korean" | "traditionalkorean" => Self::KoreanTraditional,
            "other" | "" => Self::Other,
            _ => Self::User(text.to_owned()),
        }
    }
}

impl std::fmt::Display for Category {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

impl From<String> for Category {
    fn from(text: String) -> Self {
        Self::parse(&text)
    }
}

impl From<Category> for String {
    fn from(category: Category) -> Self {
        category.as_str().to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers_round_trip() {
        for category in Category::BUILT_IN {
            assert_eq!(Category::parse(category.as_str()), category);
            assert_eq!(Category::parse(category.label()), category);
        }
        assert_eq!(
            Category::parse("  Tango "),
            Category::User("Tango".to_owned())
        );
        assert_eq!(Category::parse("K-Pop"), Category::KPop);
    }
}
