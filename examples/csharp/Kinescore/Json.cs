// A small JSON reader and writer for the kinescore messages, with no dependency beyond the base
// class library: it runs unchanged on Unity (Mono and IL2CPP: no reflection, so nothing for the
// linker to strip), Godot .NET, Mono and .NET. Unity's JsonUtility cannot read the messages (no
// dictionaries such as `rom`, no null), and Newtonsoft would be one more package to install.
//
// Objects read as Dictionary<string, object>, arrays as List<object>, numbers as double, strings,
// bools and null as themselves. Fields the reader does not know are simply left in the dictionary.

using System;
using System.Collections;
using System.Collections.Generic;
using System.Globalization;
using System.Text;

namespace Kinescore
{
    public static class Json
    {
        /// <summary>Parses one JSON value (RFC 8259); a FormatException says what is wrong and where.</summary>
        public static object Parse(string text)
        {
            if (text == null) throw new ArgumentNullException("text");
            var reader = new Reader(text);
            reader.SkipSpace();
            object value = reader.ReadValue(0);
            reader.SkipSpace();
            if (!reader.AtEnd) throw reader.Error("text after the JSON value");
            return value;
        }

        public static object Parse(byte[] utf8)
        {
            return Parse(new UTF8Encoding(false, true).GetString(utf8));
        }

        /// <summary>Writes a value made of dictionaries, lists, strings, numbers, bools and null.</summary>
        public static string Write(object value)
        {
            var output = new StringBuilder();
            WriteValue(output, value);
            return output.ToString();
        }

        const int MaxDepth = 64;

        sealed class Reader
        {
            readonly string text;
            int at;

            public Reader(string text) { this.text = text; }

            public bool AtEnd { get { return at >= text.Length; } }

            public FormatException Error(string what)
            {
                return new FormatException("JSON: " + what + " at character " + at);
            }

            public void SkipSpace()
            {
                while (at < text.Length && (text[at] == ' ' || text[at] == '\t' || text[at] == '\n' || text[at] == '\r'))
                    at++;
            }

            public object ReadValue(int depth)
            {
                if (depth > MaxDepth) throw Error("nesting deeper than " + MaxDepth);
                if (AtEnd) throw Error("end of text where a value was expected");
                char c = text[at];
                switch (c)
                {
                    case '{': return ReadObject(depth);
                    case '[': return ReadArray(depth);
                    case '"': return ReadString();
                    case 't': Expect("true"); return true;
                    case 'f': Expect("false"); return false;
                    case 'n': Expect("null"); return null;
                    default:
                        if (c == '-' || (c >= '0' && c <= '9')) return ReadNumber();
                        throw Error("unexpected '" + c + "'");
                }
            }

            void Expect(string word)
            {
                if (string.CompareOrdinal(text, at, word, 0, word.Length) != 0) throw Error("expected " + word);
                at += word.Length;
            }

            Dictionary<string, object> ReadObject(int depth)
            {
                var result = new Dictionary<string, object>(StringComparer.Ordinal);
                at++;
                SkipSpace();
                if (!AtEnd && text[at] == '}') { at++; return result; }
                while (true)
                {
                    SkipSpace();
                    if (AtEnd || text[at] != '"') throw Error("expected a field name");
                    string name = ReadString();
                    SkipSpace();
                    if (AtEnd || text[at] != ':') throw Error("expected ':' after \"" + name + "\"");
                    at++;
                    SkipSpace();
                    result[name] = ReadValue(depth + 1);
                    SkipSpace();
                    if (AtEnd) throw Error("unterminated object");
                    if (text[at] == ',') { at++; continue; }
                    if (text[at] == '}') { at++; return result; }
                    throw Error("expected ',' or '}'");
                }
            }

            List<object> ReadArray(int depth)
            {
                var result = new List<object>();
                at++;
                SkipSpace();
                if (!AtEnd && text[at] == ']') { at++; return result; }
                while (true)
                {
                    SkipSpace();
                    result.Add(ReadValue(depth + 1));
                    SkipSpace();
                    if (AtEnd) throw Error("unterminated array");
                    if (text[at] == ',') { at++; continue; }
                    if (text[at] == ']') { at++; return result; }
                    throw Error("expected ',' or ']'");
                }
            }

            string ReadString()
            {
                at++;
                var result = new StringBuilder();
                while (true)
                {
                    if (AtEnd) throw Error("unterminated string");
                    char c = text[at++];
                    if (c == '"') return result.ToString();
                    if (c < ' ') throw Error("control character in a string");
                    if (c != '\\') { result.Append(c); continue; }
                    if (AtEnd) throw Error("unterminated escape");
                    char e = text[at++];
                    switch (e)
                    {
                        case '"': result.Append('"'); break;
                        case '\\': result.Append('\\'); break;
                        case '/': result.Append('/'); break;
                        case 'b': result.Append('\b'); break;
                        case 'f': result.Append('\f'); break;
                        case 'n': result.Append('\n'); break;
                        case 'r': result.Append('\r'); break;
                        case 't': result.Append('\t'); break;
                        case 'u':
                            if (at + 4 > text.Length) throw Error("short \\u escape");
                            int code;
                            if (!int.TryParse(text.Substring(at, 4), NumberStyles.AllowHexSpecifier, CultureInfo.InvariantCulture, out code))
                                throw Error("bad \\u escape");
                            at += 4;
                            result.Append((char)code);  // surrogate pairs arrive as two escapes and join up in UTF-16
                            break;
                        default: throw Error("unknown escape \\" + e);
                    }
                }
            }

            double ReadNumber()
            {
                int start = at;
                if (text[at] == '-') at++;
                int digits = at;
                while (at < text.Length && text[at] >= '0' && text[at] <= '9') at++;
                if (at == digits) throw Error("a number needs digits");
                if (text[digits] == '0' && at - digits > 1) throw Error("a number cannot start with 0");
                if (at < text.Length && text[at] == '.')
                {
                    at++;
                    int fraction = at;
                    while (at < text.Length && text[at] >= '0' && text[at] <= '9') at++;
                    if (at == fraction) throw Error("digits expected after '.'");
                }
                if (at < text.Length && (text[at] == 'e' || text[at] == 'E'))
                {
                    at++;
                    if (at < text.Length && (text[at] == '+' || text[at] == '-')) at++;
                    int exponent = at;
                    while (at < text.Length && text[at] >= '0' && text[at] <= '9') at++;
                    if (at == exponent) throw Error("digits expected in the exponent");
                }
                string number = text.Substring(start, at - start);
                double value;
                // Mono and .NET Framework refuse a number beyond the double range (newer .NET gives infinity).
                if (!double.TryParse(number, NumberStyles.Float, CultureInfo.InvariantCulture, out value) || double.IsInfinity(value))
                {
                    at = start;
                    throw Error("number " + number + " is beyond the range of a double");
                }
                return value;
            }
        }

        static void WriteValue(StringBuilder output, object value)
        {
            if (value == null) { output.Append("null"); return; }
            var s = value as string;
            if (s != null) { WriteString(output, s); return; }
            if (value is bool) { output.Append((bool)value ? "true" : "false"); return; }
            if (value is double || value is float || value is int || value is long || value is decimal
                || value is short || value is uint || value is ulong)
            {
                double number = Convert.ToDouble(value, CultureInfo.InvariantCulture);
                if (double.IsNaN(number) || double.IsInfinity(number)) throw new ArgumentException("JSON has no " + number);
                output.Append(number.ToString("R", CultureInfo.InvariantCulture));
                return;
            }
            var map = value as IDictionary;
            if (map != null)
            {
                output.Append('{');
                bool first = true;
                foreach (DictionaryEntry entry in map)
                {
                    if (!first) output.Append(',');
                    first = false;
                    WriteString(output, Convert.ToString(entry.Key, CultureInfo.InvariantCulture));
                    output.Append(':');
                    WriteValue(output, entry.Value);
                }
                output.Append('}');
                return;
            }
            var list = value as IEnumerable;
            if (list != null)
            {
                output.Append('[');
                bool first = true;
                foreach (object item in list)
                {
                    if (!first) output.Append(',');
                    first = false;
                    WriteValue(output, item);
                }
                output.Append(']');
                return;
            }
            throw new ArgumentException("cannot write a " + value.GetType().Name + " as JSON");
        }

        static void WriteString(StringBuilder output, string s)
        {
            output.Append('"');
            foreach (char c in s)
            {
                switch (c)
                {
                    case '"': output.Append("\\\""); break;
                    case '\\': output.Append("\\\\"); break;
                    case '\n': output.Append("\\n"); break;
                    case '\r': output.Append("\\r"); break;
                    case '\t': output.Append("\\t"); break;
                    default:
                        if (c < ' ') output.Append("\\u").Append(((int)c).ToString("x4", CultureInfo.InvariantCulture));
                        else output.Append(c);
                        break;
                }
            }
            output.Append('"');
        }
    }
}
